"""Every estimator by name: the only table of names, each with its config class and factory.

The log pipeline, the onboard controller, the simulator and the benchmarks
look estimators up here and never test a concrete class. Adding an estimator
is one module plus one :func:`register` call (see ``tests/coopnav/estimators/test_registry.py``).

A name may fix some of its config's fields (``fg-batch`` is the factor graph
with ``solver.mode = "batch"``): :attr:`EstimatorSpec.fixed` lists them, and a
config file may not set them, since the name already does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from coopnav.errors import ConfigError
from coopnav.estimators.closed_form import ClosedFormConfig, ClosedFormEstimator
from coopnav.estimators.ekf import EkfConfig, EkfEstimator
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.protocol import Estimator, Pair


@dataclass(frozen=True, slots=True)
class EstimatorSpec:
    """One registered estimator.

    Attributes:
        name: Its name (CLI, config files, result files).
        summary: One line for listings.
        config_type: Its config dataclass (must have a ``pair`` field).
        build: Makes a fresh estimator from a config.
        fixed: Config fields the name itself sets (dotted path, e.g. ``"solver.mode"`` -> value).
        offline_only: Whether it only makes sense over a whole log (a batch solve per
            estimate): the onboard controller refuses it.
        drift_in_covariance: Whether its covariance grows with the distance travelled
            since the last range (it propagates the DR drift). If not (the closed form
            holds its last fix's covariance), a planner must add Eq. 27's allowance for
            the drift since :attr:`~coopnav.estimators.protocol.Estimator.ranges_used`
            last grew.
    """

    name: str
    summary: str
    config_type: type[Any]
    build: Callable[[Any], Estimator]
    fixed: Mapping[str, Any] = field(default_factory=dict)
    offline_only: bool = False
    drift_in_covariance: bool = True

    def default_config(self, pair: Pair) -> Any:
        """Its config for a pair with every other field at its default."""
        return self._fix(self.config_type(pair=pair))

    def _fix(self, config: Any) -> Any:
        for path, value in self.fixed.items():
            config = _replace_path(config, path.split("."), value)
        return config

    def make(self, pair: Pair, config: Any = None) -> Estimator:
        """A fresh estimator for a pair (default settings unless a config is given).

        Args:
            pair: The FV and the LV.
            config: A :attr:`config_type` instance; its ``pair`` and the name's
                :attr:`fixed` fields are set here.

        Returns:
            The estimator.

        Raises:
            ConfigError: If the config is of another estimator's type.
        """
        if config is None:
            return self.build(self.default_config(pair))
        if not isinstance(config, self.config_type):
            raise ConfigError(
                f"estimator {self.name!r} takes a {self.config_type.__name__}, got a {type(config).__name__}"
            )
        return self.build(self._fix(dataclasses.replace(config, pair=pair)))


def _replace_path(config: Any, path: list[str], value: Any) -> Any:
    """``config`` with the field at a dotted path replaced (nested frozen dataclasses rebuilt)."""
    head, rest = path[0], path[1:]
    inner = value if not rest else _replace_path(getattr(config, head), rest, value)
    return dataclasses.replace(config, **{head: inner})


_SPECS: dict[str, EstimatorSpec] = {}


def register(spec: EstimatorSpec) -> None:
    """Add an estimator to the table.

    Args:
        spec: The estimator.

    Raises:
        ConfigError: If its name is taken or empty, or its config has no ``pair`` field.
    """
    if not spec.name or spec.name in _SPECS or spec.name == "all":
        raise ConfigError(f"estimator name {spec.name!r} is empty, reserved or taken; choose another")
    if "pair" not in {f.name for f in dataclasses.fields(spec.config_type)}:
        raise ConfigError(f"{spec.config_type.__name__} has no 'pair' field; every estimator config needs one")
    _SPECS[spec.name] = spec


def unregister(name: str) -> None:
    """Remove an estimator (for tests that register a toy one)."""
    _SPECS.pop(name, None)


def names() -> tuple[str, ...]:
    """Every registered name, in registration order."""
    return tuple(_SPECS)


def spec(name: str) -> EstimatorSpec:
    """The registered estimator of a name.

    Raises:
        ConfigError: For an unknown name, listing the known ones.
    """
    found = _SPECS.get(name)
    if found is None:
        raise ConfigError(f"estimator {name!r} is unknown; choose from {', '.join(_SPECS)}")
    return found


def make_estimator(name: str, pair: Pair, config: Any = None) -> Estimator:
    """A fresh estimator by name (see :meth:`EstimatorSpec.make`)."""
    return spec(name).make(pair, config)


register(EstimatorSpec("closed-form", "the thesis's two-point triangulation over a window of ranges (filtered)",
                       ClosedFormConfig, ClosedFormEstimator, drift_in_covariance=False))  # fmt: skip
register(EstimatorSpec("ekf", "extended Kalman filter of the compass-bias and scale drift (filtered)",
                       EkfConfig, EkfEstimator))  # fmt: skip
register(EstimatorSpec("fg-batch", "factor graph, batch Levenberg-Marquardt over the whole log (smoothed)",
                       GraphConfig, PairGraph, {"solver.mode": "batch"}, offline_only=True))  # fmt: skip
register(EstimatorSpec("fg-isam2", "factor graph, incremental iSAM2 (filtered, onboard)",
                       GraphConfig, PairGraph, {"solver.mode": "isam2"}))  # fmt: skip
register(EstimatorSpec("fg-fixed-lag", "factor graph, iSAM2 in a fixed-lag window (filtered, bounded memory)",
                       GraphConfig, PairGraph, {"solver.mode": "fixed-lag"}))  # fmt: skip

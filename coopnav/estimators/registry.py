"""Every relative estimator by name, for the CLI, the simulator and the benchmarks."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, get_args

from coopnav.errors import ConfigError
from coopnav.estimators.base import Pair, RelativeEstimator
from coopnav.estimators.closed_form import ClosedFormConfig, ClosedFormEstimator
from coopnav.estimators.ekf import EkfConfig, EkfEstimator
from coopnav.estimators.factor_graph import FactorGraphConfig, FactorGraphEstimator

EstimatorName = Literal["closed-form", "ekf", "fg-batch", "fg-isam2", "fg-fixed-lag"]
ESTIMATOR_NAMES: tuple[EstimatorName, ...] = get_args(EstimatorName)

_FACTORIES: dict[str, Callable[[Pair], RelativeEstimator]] = {
    "closed-form": lambda pair: ClosedFormEstimator(ClosedFormConfig(pair=pair)),
    "ekf": lambda pair: EkfEstimator(EkfConfig(pair=pair)),
    "fg-batch": lambda pair: FactorGraphEstimator(FactorGraphConfig(pair=pair, mode="batch")),
    "fg-isam2": lambda pair: FactorGraphEstimator(FactorGraphConfig(pair=pair, mode="isam2")),
    "fg-fixed-lag": lambda pair: FactorGraphEstimator(FactorGraphConfig(pair=pair, mode="fixed-lag")),
}


def make_estimator(name: str, pair: Pair) -> RelativeEstimator:
    """A fresh estimator with its default settings.

    Args:
        name: One of :data:`ESTIMATOR_NAMES`.
        pair: The FV and the LV.

    Returns:
        The estimator.

    Raises:
        ConfigError: For an unknown name.
    """
    factory = _FACTORIES.get(name)
    if factory is None:
        raise ConfigError(f"estimator {name!r} is unknown; choose from {', '.join(ESTIMATOR_NAMES)}")
    return factory(pair)

"""The factor graph's one config, for the two-vehicle view and the fleet alike."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.parts import InitConfig, OdometryNoise, RangeModel, RobustKernel, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.models.drift import DriftPrior

_BEACON_DIMS = (2, 3)  # (north, east) or (north, east, depth)


@dataclass(frozen=True, slots=True)
class GraphConfig:
    """Settings of the factor graph (see :mod:`coopnav.estimators.graph`).

    Attributes:
        pair: The two vehicles whose relative correction :meth:`estimate` gives (the
            two-vehicle view takes only their messages; the fleet takes every vehicle's).
        solver: The algorithm.
        prior: Each vehicle's origin prior: the gauge's (the FV's) position and every other
            vehicle's unknown initial offset, and heading (the compass bias).
        odometry: DR noise between keyframes.
        ranges: Range noise and optional bias and scale unknowns.
        robust: The robust kernel on ranges.
        beacons: Fixed nodes: name -> ``(north, east)`` or ``(north, east, depth)`` (m).
        beacon_sigma_m: One-sigma of the beacons' known positions (their tight prior).
        init: The pair view's global initialisation and re-checks
            (:mod:`coopnav.estimators.graph.branches`).
    """

    pair: Pair = field(default_factory=Pair)
    solver: SolverConfig = field(default_factory=SolverConfig)
    prior: DriftPrior = field(default_factory=DriftPrior)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    ranges: RangeModel = field(default_factory=RangeModel)
    robust: RobustKernel = field(default_factory=RobustKernel)
    beacons: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    beacon_sigma_m: float = 1e-3
    init: InitConfig = field(default_factory=InitConfig)

    def __post_init__(self) -> None:
        for name, where in self.beacons.items():
            if not name or len(where) not in _BEACON_DIMS:
                raise ConfigError(f"beacons[{name!r}]={where!r}: give a named (north, east) or (north, east, depth)")
            for axis, v in zip(("north", "east", "depth"), where, strict=False):
                validate.finite(f"beacons[{name!r}].{axis}", v, "m")
        validate.positive("beacon_sigma_m", self.beacon_sigma_m, "m")

    def beacon_depth(self, name: str) -> float:
        """A beacon's depth (0 when only its horizontal position is given)."""
        where = self.beacons[name]
        return float(where[2]) if len(where) > _BEACON_DIMS[0] else 0.0

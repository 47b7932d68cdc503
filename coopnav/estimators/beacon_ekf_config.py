"""Settings of the fixed-beacon EKF (:class:`~coopnav.estimators.beacon_ekf.BeaconEkf`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.parts import Gate, OdometryNoise, RangeModel
from coopnav.models.drift import DriftPrior

BEACON_DIMS = (2, 3)
"""A beacon's position: ``(north, east)`` or ``(north, east, depth)``."""


@dataclass(frozen=True, slots=True)
class BeaconEkfConfig:
    """Settings of the fixed-beacon EKF.

    Attributes:
        beacons: Name -> ``(north, east)`` or ``(north, east, depth)`` (m).
        vehicle: The vehicle to track (``None``: the first one whose DR arrives).
        prior: The start pose's prior (``origin_sigma_m``, ``compass_bias_sigma_deg``).
        odometry: DR noise (as the graphs').
        ranges: Range noise and the optional per-beacon bias and common scale states.
        gate: The innovation gate (more ranges ungated than the pair EKF's: a fix from
            ranges alone needs several beacons' ranges before the state is near).
    """

    beacons: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    vehicle: str | None = None
    prior: DriftPrior = field(default_factory=DriftPrior)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    ranges: RangeModel = field(default_factory=RangeModel)
    gate: Gate = field(default_factory=lambda: Gate(ungated_ranges=10))

    def __post_init__(self) -> None:
        if not self.beacons:
            raise ConfigError("beacons={}: give at least one beacon's known position")
        for name, where in self.beacons.items():
            if len(where) not in BEACON_DIMS:
                raise ConfigError(f"beacons[{name!r}]={where!r}: give (north, east) or (north, east, depth)")
            for v in where:
                validate.finite(f"beacons[{name!r}]", v, "m")
        r = self.ranges
        if r.scale == "link" or r.scale_links or r.bias_links:
            raise ConfigError("ranges: the beacon EKF has a bias per beacon (bias=true) and one common scale "
                              "(scale='common'), no per-link choice; use fg-batch for per-link unknowns")  # fmt: skip

    def beacon_depth(self, name: str) -> float:
        """A beacon's depth (0 when only its horizontal position is given)."""
        where = self.beacons[name]
        return float(where[2]) if len(where) > BEACON_DIMS[0] else 0.0

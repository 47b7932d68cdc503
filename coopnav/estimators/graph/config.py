"""The factor graph's one config, for the two-vehicle view and the fleet alike."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.graph.factors import link_name
from coopnav.estimators.parts import InitConfig, OdometryNoise, RangeModel, RobustKernel, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.models.drift import DriftPrior

_BEACON_DIMS = (2, 3)  # (north, east) or (north, east, depth)
Calibrate = Literal["auto", "off"]
ScaleUnknown = Literal["auto", "off"]
#: An odometry scale error ``s`` must leave the DR distance positive and plausible: half or
#: one and a half times the true distance is far beyond any working odometer.
MAX_ODOMETRY_SCALE = 0.5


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
        beacon_sigma_by_name: A beacon's own one-sigma (beacon name -> m; surveys differ), before
            ``beacon_sigma_m``.
        init: The pair view's global initialisation and re-checks
            (:mod:`coopnav.estimators.graph.branches`).
        odometry_by_vehicle: A vehicle's own DR noise (vehicle name -> noise); others take
            ``odometry``.
        odometry_scale: A vehicle's odometry scale error ``s`` (its DR distance reads
            ``(1 + s)`` times the true one); the odometry factors divide its DR increments by
            ``1 + s``. Vehicles not named have none.
        range_sigma_by_link: One-sigma range noise of a link (``"a~b"``, names sorted, as
            :func:`~coopnav.estimators.graph.factors.link_name` spells it), before
            ``ranges.sigma_m`` and each range's own.
        calibrate: ``"auto"``: the offline batch smoother estimates the noise models above
            from the log itself (:mod:`coopnav.estimators.graph.calibrate`, run when the
            pair graph is finalised); ``"off"``: the values given are used as they are. The
            incremental modes never calibrate: they take values calibrated on an earlier log.
        scale_unknown: ``"auto"``: the incremental modes carry each vehicle's odometry scale
            error as an unknown of the graph (:mod:`coopnav.estimators.graph.scaled_odometry`;
            prior ``prior.scale_error_sigma`` about ``odometry_scale``), which the batch
            calibrates instead (``calibrate``); ``"off"``: the scales are held at
            ``odometry_scale`` in every mode.
    """

    pair: Pair = field(default_factory=Pair)
    solver: SolverConfig = field(default_factory=SolverConfig)
    prior: DriftPrior = field(default_factory=DriftPrior)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    ranges: RangeModel = field(default_factory=RangeModel)
    robust: RobustKernel = field(default_factory=RobustKernel)
    beacons: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    beacon_sigma_m: float = 1e-3
    beacon_sigma_by_name: Mapping[str, float] = field(default_factory=dict)
    init: InitConfig = field(default_factory=InitConfig)
    odometry_by_vehicle: Mapping[str, OdometryNoise] = field(default_factory=dict)
    odometry_scale: Mapping[str, float] = field(default_factory=dict)
    range_sigma_by_link: Mapping[str, float] = field(default_factory=dict)
    calibrate: Calibrate = "auto"
    scale_unknown: ScaleUnknown = "auto"

    def __post_init__(self) -> None:
        for name, where in self.beacons.items():
            if not name or len(where) not in _BEACON_DIMS:
                raise ConfigError(f"beacons[{name!r}]={where!r}: give a named (north, east) or (north, east, depth)")
            for axis, v in zip(("north", "east", "depth"), where, strict=False):
                validate.finite(f"beacons[{name!r}].{axis}", v, "m")
        validate.positive("beacon_sigma_m", self.beacon_sigma_m, "m")
        for name, sigma in self.beacon_sigma_by_name.items():
            if name not in self.beacons:
                raise ConfigError(f"beacon_sigma_by_name[{name!r}]: no such beacon; give its position in beacons")
            validate.positive(f"beacon_sigma_by_name[{name!r}]", sigma, "m")
        for vehicle, noise in self.odometry_by_vehicle.items():
            if not vehicle or not isinstance(noise, OdometryNoise):
                raise ConfigError(f"odometry_by_vehicle[{vehicle!r}]={noise!r}: give a vehicle and its OdometryNoise")
        for vehicle, s in self.odometry_scale.items():
            validate.in_range(f"odometry_scale[{vehicle!r}]", s, -MAX_ODOMETRY_SCALE, MAX_ODOMETRY_SCALE)
        for link, sigma in self.range_sigma_by_link.items():
            ends = link.split("~")
            if len(ends) != 2 or not all(ends) or link_name(*ends) != link:
                fix = f"{link_name(*ends)!r}" if len(ends) == 2 and all(ends) else "'a~b' (two names, sorted)"
                raise ConfigError(f"range_sigma_by_link[{link!r}]: name the link {fix}")
            validate.positive(f"range_sigma_by_link[{link!r}]", sigma, "m")
        if self.calibrate not in ("auto", "off"):
            raise ConfigError(f"calibrate={self.calibrate!r}: choose one of 'auto', 'off'")
        if self.scale_unknown not in ("auto", "off"):
            raise ConfigError(f"scale_unknown={self.scale_unknown!r}: choose one of 'auto', 'off'")

    @property
    def scale_in_state(self) -> bool:
        """Whether each vehicle's odometry scale error is an unknown of the graph (``scale_unknown``)."""
        return self.scale_unknown == "auto" and self.solver.mode != "batch"

    def odometry_of(self, vehicle: str) -> OdometryNoise:
        """A vehicle's DR noise: its own if given, else ``odometry``."""
        return self.odometry_by_vehicle.get(vehicle, self.odometry)

    def scale_of(self, vehicle: str) -> float:
        """A vehicle's odometry scale error ``s`` (0 if not given)."""
        return float(self.odometry_scale.get(vehicle, 0.0))

    def range_sigma(self, ends: tuple[str, str], measured_sigma_m: float) -> float:
        """The sigma of a range between two ends: the link's, else ``ranges.sigma_m``, else its own."""
        link = self.range_sigma_by_link.get(link_name(*ends))
        return float(link) if link is not None else self.ranges.sigma(measured_sigma_m)

    def beacon_sigma(self, name: str) -> float:
        """A beacon's position one-sigma: its own if given, else ``beacon_sigma_m`` (m)."""
        return float(self.beacon_sigma_by_name.get(name, self.beacon_sigma_m))

    def beacon_depth(self, name: str) -> float:
        """A beacon's depth (0 when only its horizontal position is given)."""
        where = self.beacons[name]
        return float(where[2]) if len(where) > _BEACON_DIMS[0] else 0.0

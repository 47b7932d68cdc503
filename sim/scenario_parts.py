"""A scenario's tables below the top level: ``[simulation]`` and each ``[[vehicle]]`` with its ``[vehicle.leader]``.

The whole file is :class:`sim.scenario.Scenario` (which re-exports these).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from coopnav import limits, validate
from coopnav.errors import ConfigError
from sim.ftl_behaviour import FtlBehaviourConfig
from sim.guidance import GuidanceParams
from sim.missions import check_raster_size
from sim.navigation import NavErrorConfig
from sim.tp_follower import TestPointConfig
from sim.vehicle import VehicleParams

Role = Literal["leader", "test-points", "ftl", "idle"]


@dataclass(frozen=True, slots=True)
class SimulationConfig:
    """The run itself.

    Attributes:
        duration_s: Simulated time.
        dt_s: Fixed integration step.
        control_period_s: Period of the behaviours' decisions.
        log_period_s: Period of the truth, DR and report rows in the log.
        seed: Seed of the one random generator.
    """

    duration_s: float = 3600.0
    dt_s: float = 0.1
    control_period_s: float = 1.0
    log_period_s: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        duration = validate.positive("duration_s", self.duration_s, "s", limits.DURATION_S)
        dt = validate.in_range("dt_s", self.dt_s, 1e-3, 1.0, "s")
        steps = limits.SIM_STEPS
        if duration / dt > steps.value:
            raise ConfigError(
                f"duration_s={self.duration_s!r} s at dt_s={self.dt_s!r} s is {duration / dt:.3g} steps, above the "
                f"limit of {steps.value:g} ({steps.why}); give a shorter duration or a longer dt_s"
            )
        for name in ("control_period_s", "log_period_s"):
            period = validate.positive(name, getattr(self, name), "s", limits.DURATION_S)
            if abs(period / self.dt_s - round(period / self.dt_s)) > 1e-9 or period < self.dt_s:
                raise ConfigError(f"{name}={period!r} s must be a whole multiple of dt_s={self.dt_s!r} s")
        validate.int_at_least("seed", self.seed, 0)

    def every(self, period_s: float) -> int:
        """Steps per ``period_s`` (a whole multiple of the step, checked above)."""
        return round(period_s / self.dt_s)


@dataclass(frozen=True, slots=True)
class RasterConfig:
    """A lawnmower mission (see :func:`sim.missions.raster`)."""

    line_length_m: float = 200.0
    line_spacing_m: float = 20.0
    n_lines: int = 11
    depth_m: float = 5.0
    speed_mps: float = 1.5
    heading_deg: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)
    first_turn: Literal["starboard", "port"] = "starboard"

    def __post_init__(self) -> None:
        # Checked here, not only when the mission is built, so a scenario fails at load
        # with the key's path, before the raster's waypoints are allocated.
        check_raster_size(self.line_length_m, self.line_spacing_m, self.n_lines)


@dataclass(frozen=True, slots=True)
class LeaderConfig:
    """The leader's mission and who it reports to.

    Attributes:
        mission: ``"thesis-raster"``, ``"raster"`` (then the ``raster`` table), or
            a mission TOML file, relative to the scenario file.
        raster: The raster, for ``mission = "raster"``.
        followers: Vehicles sent an unasked status report at every waypoint change.
        report_on_waypoint_change: Send those reports (off: followers must ask).
    """

    mission: str = "thesis-raster"
    raster: RasterConfig | None = None
    followers: tuple[str, ...] = ()
    report_on_waypoint_change: bool = True


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """One vehicle.

    Attributes:
        name: Unique name.
        role: ``"leader"``, ``"test-points"`` (the scripted FV), ``"ftl"``
            (the closed-loop follow-the-leader FV) or ``"idle"``.
        start: Start position ``(north, east)``.
        heading_deg: Start heading.
        dynamics: Manoeuvring limits.
        guidance: Waypoint following.
        nav_error: DR error sources.
        leader: Settings for role ``"leader"``.
        test_points: Settings for role ``"test-points"``.
        ftl: Settings for role ``"ftl"``.
    """

    name: str
    role: Role = "idle"
    start: tuple[float, float] = (0.0, 0.0)
    heading_deg: float = 0.0
    dynamics: VehicleParams = field(default_factory=VehicleParams)
    guidance: GuidanceParams = field(default_factory=GuidanceParams)
    nav_error: NavErrorConfig = field(default_factory=NavErrorConfig)
    leader: LeaderConfig | None = None
    test_points: TestPointConfig | None = None
    ftl: FtlBehaviourConfig | None = None

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("name is empty; give every vehicle a unique name")
        validate.in_range("heading_deg", self.heading_deg, -360.0, 360.0, "deg")
        for i, v in enumerate(self.start):
            validate.magnitude_at_most(f"start[{i}]", v, limits.DISTANCE_M, "m")
        if self.role == "leader" and self.leader is None:
            object.__setattr__(self, "leader", LeaderConfig())
        if self.role == "test-points" and self.test_points is None:
            object.__setattr__(self, "test_points", TestPointConfig())
        if self.role == "ftl" and self.ftl is None:
            object.__setattr__(self, "ftl", FtlBehaviourConfig())

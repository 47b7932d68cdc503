"""Scenarios: a whole simulated mission in one validated TOML file.

```toml
name = "thesis-correction"
[simulation]          # SimulationConfig
duration_s = 3600.0
[modem]               # sim.modem.ModemConfig
range_sigma_m = 1.0
[[modem.dead_zones]]  # sim.modem.DeadZone
after_leg = 4
vehicle = "lv"
duration_s = 60.0
[[vehicle]]           # VehicleConfig
name = "lv"
role = "leader"
[vehicle.dynamics]    # sim.vehicle.VehicleParams
[vehicle.guidance]    # sim.guidance.GuidanceParams
[vehicle.nav_error]   # sim.navigation.NavErrorConfig
[vehicle.leader]      # LeaderConfig (role "leader")
mission = "thesis-raster"
[[vehicle]]
name = "fv"
role = "test-points"
[vehicle.test_points] # sim.tp_follower.TestPointConfig (role "test-points")
[[ranging]]           # sim.ranging.RangingConfig: scheduled TWTT pings to any vehicles
vehicle = "fv"
```

Every key of every table is checked (:mod:`coopnav.io.configfile`): an unknown
key, a wrong type or a bad value stops the load with the key's path and what
is allowed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.io.configfile import from_mapping, load_toml
from sim import paths
from sim.ftl_behaviour import FtlBehaviourConfig, ftl_estimator_config, pop_estimator_configs
from sim.guidance import GuidanceParams
from sim.missions import Mission, check_raster_size, load_mission, raster, thesis_raster
from sim.modem import ModemConfig
from sim.navigation import NavErrorConfig
from sim.ranging import RangingConfig, RangingPlan, resolve
from sim.tp_follower import TestPointConfig
from sim.vehicle import VehicleParams

SCENARIOS_DIR = paths.SCENARIOS_DIR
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


@dataclass(frozen=True, slots=True)
class Scenario:
    """A whole simulated mission.

    Attributes:
        name: Label.
        simulation: The run.
        modem: The acoustic channel.
        vehicle: The vehicles (at least one).
        ranging: Scheduled ranging between any pairs (:mod:`sim.ranging`).
        base_dir: Directory that relative mission files are resolved against.
    """

    name: str = "scenario"
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    modem: ModemConfig = field(default_factory=ModemConfig)
    vehicle: tuple[VehicleConfig, ...] = ()
    ranging: tuple[RangingConfig, ...] = ()
    base_dir: str = "."

    def __post_init__(self) -> None:
        if not self.vehicle:
            raise ConfigError("no [[vehicle]] tables; a scenario needs at least one vehicle")
        names = [v.name for v in self.vehicle]
        dup = next((n for n in names if names.count(n) > 1), None)
        if dup is not None:
            raise ConfigError(f"vehicle name {dup!r} is used twice; names must be unique")
        known = set(names)
        for v in self.vehicle:
            refs = (v.leader.followers if v.leader else ()) + ((v.test_points.leader,) if v.test_points else ())
            refs += ((v.ftl.leader, *v.ftl.followers)) if v.ftl else ()
            for ref in refs:
                if ref not in known:
                    raise ConfigError(f"vehicle {v.name!r} refers to unknown vehicle {ref!r}; known: {sorted(known)}")
        _check_chains(self.vehicle)
        for z in self.modem.dead_zones:
            if z.after_leg is not None and z.vehicle not in known:
                raise ConfigError(f"modem.dead_zones: unknown vehicle {z.vehicle!r}; known: {sorted(known)}")
        self.ranging_plans()  # checks the tables against the fleet and the channel

    def as_metadata(self) -> dict[str, Any]:
        """The scenario as a log header records it: every field but ``base_dir``.

        ``base_dir`` is where this machine keeps the file, not part of the mission:
        in a log it would make the same scenario run by relative path, absolute path
        or bundled name give different bytes, and put install paths into logs.
        Mission files stay named as the scenario names them.

        Returns:
            Plain data (``dataclasses.asdict``) without ``base_dir``.
        """
        data = dataclasses.asdict(self)
        del data["base_dir"]
        return data

    def ranging_plans(self) -> tuple[RangingPlan, ...]:
        """The ``[[ranging]]`` tables with their defaults resolved (see :func:`sim.ranging.resolve`)."""
        return resolve(self.ranging, self.modem, [v.name for v in self.vehicle])

    def mission_of(self, v: VehicleConfig) -> Mission:
        """The mission a leader flies.

        Args:
            v: A vehicle with role ``"leader"``.

        Returns:
            The mission.
        """
        assert v.leader is not None
        lead = v.leader
        if lead.mission == "thesis-raster":
            return thesis_raster()
        if lead.mission == "raster":
            r = lead.raster or RasterConfig()
            return raster(**dataclasses.asdict(r))
        path = Path(lead.mission)
        return load_mission(path if path.is_absolute() else Path(self.base_dir) / path)

    def subset(self, names: Sequence[str]) -> Scenario:
        """The same scenario with only some of its vehicles (and the ranging among them).

        Ranging tables of the vehicles dropped go; explicit target lists keep only
        the vehicles kept. Defaults (every other vehicle, the TDMA frame) resolve
        again over the smaller fleet.

        Args:
            names: The vehicles to keep.

        Returns:
            The scenario.

        Raises:
            ConfigError: If a name is unknown, or a kept vehicle refers to one dropped.
        """
        known = {v.name for v in self.vehicle}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ConfigError(f"subset: unknown vehicle {unknown[0]!r}; known: {sorted(known)}")
        keep = set(names)
        ranging = tuple(
            dataclasses.replace(r, targets=tuple(t for t in r.targets if t in keep))
            for r in self.ranging
            if r.vehicle in keep and (not r.targets or keep & set(r.targets))
        )
        vehicles = tuple(v for v in self.vehicle if v.name in keep)
        return dataclasses.replace(self, vehicle=vehicles, ranging=ranging)

    def with_overrides(self, *, seed: int | None = None, duration_s: float | None = None) -> Scenario:
        """A copy with the CLI's ``--seed`` / ``--duration`` applied.

        Args:
            seed: New seed.
            duration_s: New duration.

        Returns:
            The scenario.
        """
        sim = self.simulation
        changes: dict[str, Any] = {}
        if seed is not None:
            changes["seed"] = seed
        if duration_s is not None:
            changes["duration_s"] = duration_s
        return dataclasses.replace(self, simulation=dataclasses.replace(sim, **changes))


def scenario_from_mapping(data: Mapping[str, Any], where: str, base_dir: str = ".") -> Scenario:
    """Build a scenario from a parsed TOML table.

    Args:
        data: The table.
        where: Name for messages (usually the file name).
        base_dir: Where relative mission files live.

    Returns:
        The scenario.
    """
    data, estimator_tables = pop_estimator_configs(data)
    scenario = from_mapping(Scenario, data, where, internal={"base_dir": base_dir})
    if not estimator_tables:
        return scenario
    vehicles = list(scenario.vehicle)
    for i, table in estimator_tables.items():
        ftl = vehicles[i].ftl
        assert ftl is not None  # its [vehicle.ftl] table held the estimator's
        config = ftl_estimator_config(ftl.estimator, table, f"{where}.vehicle[{i}].ftl.estimator_config")
        vehicles[i] = dataclasses.replace(vehicles[i], ftl=dataclasses.replace(ftl, estimator_config=config))
    return dataclasses.replace(scenario, vehicle=tuple(vehicles))


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file.

    Args:
        path: The TOML file.

    Returns:
        The scenario.
    """
    p = Path(path)
    scenario = scenario_from_mapping(load_toml(p), p.name, str(p.parent))
    for i, v in enumerate(scenario.vehicle):  # resolve missions now, so a bad mission file fails at load
        if v.role == "leader":
            try:
                scenario.mission_of(v)
            except ConfigError as exc:
                raise ConfigError(f"{p.name}: vehicle[{i}].leader.mission: {exc}") from None
    return scenario


def _check_chains(vehicles: Sequence[VehicleConfig]) -> None:
    """Every FTL vehicle's chain of leaders ends at a vehicle that follows no one (no cycle, no self)."""
    leader_of = {v.name: v.ftl.leader for v in vehicles if v.ftl is not None}
    followers_of = {v.name: v.ftl.followers for v in vehicles if v.ftl is not None}
    for name, leader in leader_of.items():
        if leader in followers_of and name not in followers_of[leader]:
            raise ConfigError(f"vehicle {name!r} follows {leader!r}, whose [vehicle.ftl] followers do not list it; "
                              f"add {name!r} there so {leader!r} serves it its plan")  # fmt: skip
        seen = [name]
        while seen[-1] in leader_of:
            nxt = leader_of[seen[-1]]
            if nxt in seen:
                raise ConfigError(f"vehicle {name!r}: its chain of leaders {' -> '.join([*seen, nxt])} is a cycle; "
                                  "end every chain at a vehicle that follows no one")  # fmt: skip
            seen.append(nxt)

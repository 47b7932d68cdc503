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

The tables below the top level are :mod:`sim.scenario_parts`' (re-exported here).
Every key of every table is checked (:mod:`coopnav.io.configfile`): an unknown
key, a wrong type or a bad value stops the load with the key's path and what
is allowed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from coopnav.errors import ConfigError
from coopnav.io.configfile import from_mapping, load_toml
from sim import paths
from sim.ftl_behaviour import ftl_estimator_config, pop_estimator_configs
from sim.missions import Mission, load_mission, raster, thesis_raster
from sim.modem import ModemConfig
from sim.ranging import RangingConfig, RangingPlan, resolve
from sim.scenario_parts import LeaderConfig, RasterConfig, Role, SimulationConfig, VehicleConfig

# The tables below the top level are sim.scenario_parts'; importers take them from here too.
__all__ = ["SCENARIOS_DIR", "LeaderConfig", "RasterConfig", "Role", "Scenario", "SimulationConfig", "VehicleConfig",
           "load_scenario", "scenario_from_mapping"]  # fmt: skip

SCENARIOS_DIR = paths.SCENARIOS_DIR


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
            refs += (v.ftl.leader, *v.ftl.followers, *v.ftl.neighbours) if v.ftl else ()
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
    """Every FTL vehicle's chain of leaders ends at a vehicle that follows no one (no cycle, no self).

    Neighbours follow the same leader, or are the leader: they are told plans in that leader's frame.
    """
    leader_of = {v.name: v.ftl.leader for v in vehicles if v.ftl is not None}
    followers_of = {v.name: v.ftl.followers for v in vehicles if v.ftl is not None}
    for v in vehicles:
        for other in v.ftl.neighbours if v.ftl is not None else ():
            leader = leader_of[v.name]
            if other != leader and leader_of.get(other) != leader:
                raise ConfigError(f"vehicle {v.name!r} lists neighbour {other!r}, which neither is nor follows its "
                                  f"leader {leader!r}; neighbours are told plans in that leader's frame")  # fmt: skip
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

"""sim.scenario: bundled scenarios load; bad scenario files are refused with the key's path."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from coopnav.errors import ConfigError
from sim.modem import DeadZone, ModemConfig
from sim.scenario import (
    SCENARIOS_DIR,
    LeaderConfig,
    Scenario,
    SimulationConfig,
    VehicleConfig,
    load_scenario,
    scenario_from_mapping,
)

BUNDLED = sorted(SCENARIOS_DIR.glob("*.toml"))

GOOD = """\
name = "small"

[simulation]
duration_s = 10.0
dt_s = 0.1
log_period_s = 1.0
seed = 3

[modem]
range_sigma_m = 0.5

[[vehicle]]
name = "lv"
role = "leader"
[vehicle.dynamics]
max_speed_mps = 1.5
[vehicle.leader]
mission = "raster"
followers = ["fv"]

[[vehicle]]
name = "fv"
role = "test-points"
start = [-20.0, 0.0]
[vehicle.test_points]
leader = "lv"
"""


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def edited(old: str, new: str, count: int = 1) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, count)


def refused(tmp_path: Path, text: str) -> str:
    """The message of the ConfigError that loading ``text`` raises."""
    with pytest.raises(ConfigError) as info:
        load_scenario(write(tmp_path, text))
    return str(info.value)


# --- bundled scenarios ------------------------------------------------------------------------


def test_the_bundled_scenarios_are_there() -> None:
    assert {p.stem for p in BUNDLED} >= {
        "thesis-raster",
        "thesis-raster-dead-zone",
        "thesis-correction",
        "long-drift",
    }


@pytest.mark.parametrize("path", BUNDLED, ids=[p.stem for p in BUNDLED])
def test_every_bundled_scenario_loads(path: Path) -> None:
    scenario = load_scenario(path)
    assert isinstance(scenario, Scenario)
    assert len(scenario.vehicle) >= 1
    names = [v.name for v in scenario.vehicle]
    assert len(set(names)) == len(names)
    assert scenario.name == path.stem
    assert Path(scenario.base_dir) == path.parent
    for v in scenario.vehicle:
        if v.role == "leader":
            assert len(scenario.mission_of(v).waypoints) >= 2


def test_the_dead_zone_scenario_opens_a_60_s_zone_after_the_leaders_fourth_leg() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-raster-dead-zone.toml")
    assert scenario.modem.dead_zones == (DeadZone(duration_s=60.0, after_leg=4, vehicle="lv"),)
    roles = {v.name: v.role for v in scenario.vehicle}
    assert roles["lv"] == "leader"


def test_a_relative_mission_file_is_resolved_against_the_scenario_directory() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-correction.toml")
    lv = scenario.vehicle[0]
    assert lv.leader == LeaderConfig(mission="missions/straight-leg.toml", followers=("fv",))
    assert scenario.mission_of(lv).waypoints


# --- a small scenario written here ------------------------------------------------------------


def test_the_small_scenario_loads_with_its_values_and_defaults(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, GOOD, "small.toml"))
    assert scenario.name == "small"
    assert scenario.simulation == SimulationConfig(duration_s=10.0, dt_s=0.1, log_period_s=1.0, seed=3)
    assert scenario.modem == ModemConfig(range_sigma_m=0.5)
    lv, fv = scenario.vehicle
    assert lv.dynamics.max_speed_mps == 1.5
    assert isinstance(lv.dynamics.max_speed_mps, float)
    assert lv.leader == LeaderConfig(mission="raster", followers=("fv",))
    assert fv.start == (-20.0, 0.0)
    assert fv.leader is None
    assert fv.test_points is not None
    assert fv.test_points.leader == "lv"
    assert scenario.base_dir == str(tmp_path)


def test_a_role_gets_its_default_settings_table(tmp_path: Path) -> None:
    text = 'name = "x"\n[[vehicle]]\nname = "lv"\nrole = "leader"\n[[vehicle]]\nname = "node"\n'
    scenario = load_scenario(write(tmp_path, text))
    lv, node = scenario.vehicle
    assert lv.leader == LeaderConfig()
    assert node.role == "idle"
    assert node.leader is None
    assert node.test_points is None


def test_with_overrides_changes_only_seed_and_duration(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, GOOD, "small.toml"))
    changed = scenario.with_overrides(seed=5, duration_s=10)
    assert changed.simulation.seed == 5
    assert changed.simulation.duration_s == 10
    assert changed.simulation == dataclasses.replace(scenario.simulation, seed=5, duration_s=10.0)
    for name in ("name", "modem", "vehicle", "base_dir"):
        assert getattr(changed, name) == getattr(scenario, name), name
    assert scenario.simulation.seed == 3  # the original is untouched
    assert scenario.simulation.duration_s == 10.0
    longer = scenario.with_overrides(duration_s=600.0)
    assert longer.simulation == dataclasses.replace(scenario.simulation, duration_s=600.0)
    assert scenario.with_overrides() == scenario
    assert scenario.with_overrides(seed=0).simulation.seed == 0


def test_with_overrides_validates_the_new_values(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, GOOD, "small.toml"))
    with pytest.raises(ConfigError, match=r"duration_s=-1\.0 s must be > 0"):
        scenario.with_overrides(duration_s=-1.0)
    with pytest.raises(ConfigError, match=r"seed=-2 must be an integer >= 0"):
        scenario.with_overrides(seed=-2)


# --- bad scenario files -----------------------------------------------------------------------


def test_an_unknown_top_level_key_is_named(tmp_path: Path) -> None:
    message = refused(tmp_path, "colour = 1\n" + GOOD)
    assert message.startswith("bad.toml: unknown key 'colour'")
    assert "allowed keys: " in message


def test_the_top_level_allowed_keys_are_the_ones_a_file_may_use(tmp_path: Path) -> None:
    # base_dir is filled in by the loader and refused in a file, so it is not offered either
    message = refused(tmp_path, "colour = 1\n" + GOOD)
    assert message == "bad.toml: unknown key 'colour'; allowed keys: modem, name, ranging, simulation, vehicle"


def test_base_dir_is_refused_in_a_file(tmp_path: Path) -> None:
    message = refused(tmp_path, 'base_dir = "/"\n' + GOOD)
    assert message == "bad.toml: unknown key 'base_dir'; allowed keys: modem, name, ranging, simulation, vehicle"
    with pytest.raises(ConfigError, match="unknown key 'base_dir'"):
        scenario_from_mapping({"base_dir": "/", "vehicle": [{"name": "a"}]}, "where")


def test_an_unknown_dynamics_key_names_the_table_and_the_allowed_keys(tmp_path: Path) -> None:
    message = refused(tmp_path, edited("max_speed_mps = 1.5", "max_speed_mps = 1.5\nmax_sped = 2.0"))
    assert "vehicle[0].dynamics: unknown key 'max_sped'" in message
    allowed = message.split("allowed keys: ")[1].split(", ")
    assert allowed == sorted(
        [
            "depth_m",
            "heading_time_constant_s",
            "max_speed_mps",
            "max_turn_rate_dps",
            "min_speed_mps",
            "speed_time_constant_s",
        ]
    )


def test_an_unknown_key_in_the_second_vehicle_names_its_index(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('leader = "lv"\n', 'leader = "lv"\nfoo = 1\n'))
    assert "vehicle[1].test_points: unknown key 'foo'" in message


@pytest.mark.parametrize(
    ("value", "shown"),
    [('"fast"', "'fast'"), ("true", "True"), ("[1.5]", r"\[1\.5\]"), ("{ a = 1 }", r"\{'a': 1\}")],
)
def test_a_non_number_where_a_number_belongs_is_named(tmp_path: Path, value: str, shown: str) -> None:
    message = refused(tmp_path, edited("max_speed_mps = 1.5", f"max_speed_mps = {value}"))
    assert re.search(rf"vehicle\[0\]\.dynamics\.max_speed_mps={shown} must be a number", message), message


def test_an_integer_is_a_number(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, edited("max_speed_mps = 1.5", "max_speed_mps = 2")))
    assert scenario.vehicle[0].dynamics.max_speed_mps == 2.0
    assert isinstance(scenario.vehicle[0].dynamics.max_speed_mps, float)


@pytest.mark.parametrize(("value", "shown"), [("true", "True"), ("1.0", r"1\.0"), ('"1"', "'1'")])
def test_the_seed_must_be_an_integer(tmp_path: Path, value: str, shown: str) -> None:
    message = refused(tmp_path, edited("seed = 3", f"seed = {value}"))
    assert re.search(rf"simulation\.seed={shown} must be an integer", message), message


def test_a_negative_max_speed_is_refused_with_the_table_path(tmp_path: Path) -> None:
    message = refused(tmp_path, edited("max_speed_mps = 1.5", "max_speed_mps = -1.0"))
    assert message == "bad.toml.vehicle[0].dynamics: max_speed_mps=-1.0 m/s must be > 0"


def test_an_unknown_role_lists_the_choices(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('role = "leader"', 'role = "pilot"'))
    assert "vehicle[0].role='pilot'" in message
    assert "choose one of 'leader', 'test-points', 'ftl', 'idle'" in message


def test_duplicate_vehicle_names_are_refused(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('name = "fv"', 'name = "lv"'))
    assert "vehicle name 'lv' is used twice" in message
    assert message.startswith("bad.toml: ")


def test_a_follower_that_is_not_a_vehicle_is_refused(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('followers = ["fv"]', 'followers = ["fv", "ghost"]'))
    assert "vehicle 'lv' refers to unknown vehicle 'ghost'" in message
    assert "known: ['fv', 'lv']" in message


def test_a_test_point_leader_that_is_not_a_vehicle_is_refused(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('leader = "lv"\n', 'leader = "boss"\n'))
    assert "vehicle 'fv' refers to unknown vehicle 'boss'" in message


def test_a_dead_zone_after_a_leg_of_an_unknown_vehicle_is_refused(tmp_path: Path) -> None:
    zone = '[[modem.dead_zones]]\nafter_leg = 4\nvehicle = "ghost"\nduration_s = 60.0\n\n'
    message = refused(tmp_path, edited("[[vehicle]]", zone + "[[vehicle]]"))
    assert "modem.dead_zones: unknown vehicle 'ghost'" in message
    assert "known: ['fv', 'lv']" in message


def test_a_bad_dead_zone_names_its_index(tmp_path: Path) -> None:
    zones = "[[modem.dead_zones]]\nstart_s = 5.0\n[[modem.dead_zones]]\nafter_leg = 2\n\n"
    message = refused(tmp_path, edited("[[vehicle]]", zones + "[[vehicle]]"))
    assert "modem.dead_zones[1]: a dead zone with after_leg needs the vehicle" in message


def test_log_period_must_be_a_multiple_of_the_step(tmp_path: Path) -> None:
    message = refused(tmp_path, edited("log_period_s = 1.0", "log_period_s = 0.15"))
    assert message == "bad.toml.simulation: log_period_s=0.15 s must be a whole multiple of dt_s=0.1 s"


def test_a_missing_mission_file_is_named(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('mission = "raster"', 'mission = "missions/nope.toml"'))
    assert str(tmp_path / "missions" / "nope.toml") in message
    assert "No such file" in message


def test_a_missing_mission_file_error_names_the_key_path(tmp_path: Path) -> None:
    # Every other bad value names where it is in the scenario; a bad mission path should too.
    message = refused(tmp_path, edited('mission = "raster"', 'mission = "missions/nope.toml"'))
    assert "bad.toml" in message
    assert "vehicle[0].leader.mission" in message


def test_invalid_toml_names_the_file(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('name = "small"', 'name = "small'))
    assert message.startswith(f"{tmp_path / 'bad.toml'} is not valid TOML")
    assert "line 1" in message


def test_an_unreadable_scenario_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"cannot read .*absent\.toml"):
        load_scenario(tmp_path / "absent.toml")


def test_a_scenario_needs_a_vehicle(tmp_path: Path) -> None:
    assert refused(tmp_path, 'name = "x"\n') == (
        "bad.toml: no [[vehicle]] tables; a scenario needs at least one vehicle"
    )


def test_a_vehicle_needs_a_name(tmp_path: Path) -> None:
    message = refused(tmp_path, edited('name = "lv"\n', ""))
    assert message == "bad.toml.vehicle[0]: missing key 'name'"


def test_a_start_position_needs_two_coordinates(tmp_path: Path) -> None:
    message = refused(tmp_path, edited("start = [-20.0, 0.0]", "start = [-20.0]"))
    assert "vehicle[1].start=[-20.0] must have 2 elements" in message


def test_scenario_dataclasses_check_themselves() -> None:
    with pytest.raises(ConfigError, match="name is empty"):
        VehicleConfig(name="")
    with pytest.raises(ConfigError, match=r"heading_deg=400\.0 deg is outside \[-360, 360\]"):
        VehicleConfig(name="a", heading_deg=400.0)
    with pytest.raises(ConfigError, match=r"control_period_s=0\.05 s must be a whole multiple"):
        SimulationConfig(control_period_s=0.05)
    with pytest.raises(ConfigError, match="no \\[\\[vehicle\\]\\] tables"):
        Scenario()

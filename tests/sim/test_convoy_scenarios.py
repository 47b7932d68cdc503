"""The convoy and formation scenarios: their geometry, their checks, and what a relaying follower tells."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from coopnav.errors import ConfigError
from sim.engine import Simulation
from sim.ftl_behaviour import FtlBehaviourConfig, FtlFollowerBehaviour
from sim.scenario import SCENARIOS_DIR, Scenario, VehicleConfig, load_scenario


def ftl_of(scenario: Scenario, name: str) -> FtlBehaviourConfig:
    ftl = next(v.ftl for v in scenario.vehicle if v.name == name)
    assert ftl is not None
    return ftl


def test_the_convoys_lines_are_twice_the_chains_slots_apart() -> None:
    convoy = load_scenario(SCENARIOS_DIR / "convoy-3.toml")
    lv = convoy.vehicle[0]
    assert lv.leader is not None
    assert lv.leader.raster is not None
    clearance = ftl_of(convoy, "fv1").follower.ftl.clearance_m
    assert clearance == pytest.approx(15.2)
    assert lv.leader.raster.line_spacing_m == pytest.approx(2.0 * 2.0 * clearance)  # two slots, twice over
    assert (ftl_of(convoy, "fv1").followers, ftl_of(convoy, "fv2").leader, ftl_of(convoy, "fv2").neighbours) == (
        ("fv2",), "fv1", ("fv1",))  # fmt: skip


def test_the_formation_flies_two_a_side_and_neighbours_tell_each_other() -> None:
    formation = load_scenario(SCENARIOS_DIR / "formation-4.toml")
    names = ("fv1", "fv2", "fv3", "fv4")
    assert [ftl_of(formation, n).follower.ftl.starboard_m for n in names] == [25.0, 50.0, -25.0, -50.0]
    assert [ftl_of(formation, n).neighbours for n in names] == [("fv2",), ("fv1",), ("fv4",), ("fv3",)]
    mission = formation.mission_of(formation.vehicle[0])
    # Every turn of the square is a right angle to starboard (clockwise), so the sides keep their order.
    points = [(0.0, 0.0), *((w.north, w.east) for w in mission.waypoints)]
    for a, b, c in zip(points, points[1:], points[2:], strict=False):
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        assert cross > 0.0  # north-east coordinates: a positive cross product turns to starboard


def with_ftl(scenario: Scenario, name: str, **changes: Any) -> Scenario:
    def changed(v: VehicleConfig) -> VehicleConfig:
        if v.name != name or v.ftl is None:
            return v
        return dataclasses.replace(v, ftl=dataclasses.replace(v.ftl, **changes))

    return dataclasses.replace(scenario, vehicle=tuple(map(changed, scenario.vehicle)))


def test_a_neighbour_must_share_the_leader_or_be_it() -> None:
    formation = load_scenario(SCENARIOS_DIR / "formation-4.toml")
    convoy = load_scenario(SCENARIOS_DIR / "convoy-3.toml")
    with pytest.raises(ConfigError, match=r"^vehicle 'fv1' refers to unknown vehicle 'fv9'"):
        with_ftl(formation, "fv1", neighbours=("fv9",))
    # In the convoy fv1 follows the LV; fv2, which follows fv1, is no neighbour of fv1.
    with pytest.raises(ConfigError, match=r"^vehicle 'fv1' lists neighbour 'fv2', which neither is nor follows"):
        with_ftl(convoy, "fv1", followers=(), neighbours=("fv2",))
    with pytest.raises(ConfigError, match=r"^\['fv2'\] are both followers and neighbours"):
        FtlBehaviourConfig(leader="lv", followers=("fv2",), neighbours=("fv2",))
    with pytest.raises(ConfigError, match=r"^followers=\('lv',\) include the leader 'lv'"):
        FtlBehaviourConfig(leader="lv", followers=("lv",))


def test_fv2_predicts_fv1_along_what_fv1_commands() -> None:
    # Five minutes: the chain starts and flies the first line.
    sim = Simulation(load_scenario(SCENARIOS_DIR / "convoy-3.toml").with_overrides(duration_s=300.0))
    by_name = {v.cfg.name: v for v in sim.vehicles}
    fv1, fv2 = by_name["fv1"], by_name["fv2"]
    fv1_does, fv2_does = fv1.behaviour, fv2.behaviour
    assert isinstance(fv1_does, FtlFollowerBehaviour)
    assert isinstance(fv2_does, FtlFollowerBehaviour)
    errors: list[float] = []

    def tick(_: Simulation) -> None:
        belief = fv2_does.controller.follower.belief
        if belief is not None:  # fv2's prediction of fv1, in fv1's DR frame: against fv1's own DR
            errors.append(math.hypot(belief.north - fv1.dr.north, belief.east - fv1.dr.east))

    sim.run(lambda _: None, on_log_tick=tick)
    e = np.array(errors)
    relay = fv1_does.relay
    assert relay is not None
    # Told when off by 5 m, at most every 10 s, at least every 30 s: 300 s gives 10 to 30 reports
    # (measured 15).
    assert 10 <= relay.logic.unasked <= 30
    # Good to the 5 m tolerance most of the time, but for the 10 s least interval and lost reports
    # (measured: mean 2.3 m, 95th percentile 5.1 m, worst 10.6 m).
    assert float(e.mean()) < relay.config.tolerance_m
    assert float(np.percentile(e, 95)) < 2.0 * relay.config.tolerance_m
    # fv2 tells fv1 its plan back, and fv1 keeps clear of it.
    assert [n.vehicle for n in fv1_does.controller.follower.neighbours] == ["fv2"]

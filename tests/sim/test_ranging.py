"""sim.ranging: the round-robin TDMA schedule, its checks, and a small fleet ranging every pair."""

from __future__ import annotations

import itertools
from collections import Counter
from typing import Any

import pytest

from coopnav.errors import ConfigError
from coopnav.messages import CommsEvent, Message, RangeMeasurement
from sim.engine import Simulation
from sim.modem import ModemConfig
from sim.navigation import steady_error_rate_percent_dt
from sim.ranging import RangingConfig, RangingPlan, RangingSchedule, resolve, slot_s
from sim.scenario import SCENARIOS_DIR, Scenario, SimulationConfig, VehicleConfig, load_scenario, scenario_from_mapping

#: Idle vehicles on a 300 m square, with one in the middle: ranges 150-424 m.
SPOTS = {"a": (0.0, 0.0), "b": (300.0, 0.0), "c": (0.0, 300.0), "d": (150.0, 150.0)}


def test_the_slot_is_the_ranging_cycle_at_the_maximum_range() -> None:
    # Default modem: 2 x (0.2 s + 3000 m / 1500 m/s) + 0.5 s = 4.9 s, above its 3 s cycle.
    assert slot_s(ModemConfig()) == pytest.approx(4.9)
    # Short range: the modem's own 3 s cycle is the floor.
    assert slot_s(ModemConfig(max_range_m=300.0)) == pytest.approx(3.0)


def test_a_schedule_pings_its_targets_in_turn() -> None:
    schedule = RangingSchedule(RangingPlan("a", ("b", "c", "d"), period_s=10.0, offset_s=2.0))
    assert schedule.due(1.9) == []
    assert schedule.due(2.0) == ["b"]
    assert schedule.due(11.9) == []
    assert schedule.due(12.0) == ["c"]
    # A late call gets every ping that fell due, oldest first, and the turn goes on from there.
    assert schedule.due(32.0) == ["d", "b"]
    assert schedule.due(42.0) == ["c"]
    assert schedule.sent == 5


def test_pings_by_counts_from_the_offset() -> None:
    plan = RangingPlan("a", ("b",), period_s=3.0, offset_s=1.5)
    assert [plan.pings_by(t) for t in (0.0, 1.5, 4.4, 4.5, 301.5)] == [0, 1, 1, 2, 101]


def test_defaults_make_a_tdma_frame_of_every_other_vehicle() -> None:
    modem = ModemConfig(max_range_m=1500.0)  # slot 2 x (0.2 + 1) + 0.5 = 2.9 s: the 3 s cycle
    plans = resolve([RangingConfig(v) for v in "abc"], modem, list("abcd"))
    assert [p.targets for p in plans] == [("b", "c", "d"), ("a", "c", "d"), ("a", "b", "d")]
    assert [p.period_s for p in plans] == pytest.approx([9.0, 9.0, 9.0])
    assert [p.offset_s for p in plans] == pytest.approx([0.0, 3.0, 6.0])


@pytest.mark.parametrize(
    ("entries", "match"),
    [
        ([RangingConfig("a", ("b", "zz"))], r"ranging\[0\]\.targets: unknown vehicle 'zz'"),
        ([RangingConfig("zz")], r"ranging\[0\]: unknown vehicle 'zz'"),
        ([RangingConfig("a", ("a", "b"))], r"'a' cannot range to itself"),
        ([RangingConfig("a"), RangingConfig("a")], r"'a' has two \[\[ranging\]\] tables"),
        # Four pingers at 4.9 s slots need 19.6 s; 12 s is 163 % of the air time.
        ([RangingConfig(v, period_s=12.0) for v in "abcd"], r"period_s too short for the channel.*>= 19\.6 s"),
    ],
)
def test_bad_ranging_tables_are_refused(entries: list[RangingConfig], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        resolve(entries, ModemConfig(), list("abcd"))


def _table(**ranging: Any) -> dict[str, Any]:
    vehicles = [{"name": n, "start": list(p)} for n, p in SPOTS.items()]
    return {"vehicle": vehicles, "ranging": [{"vehicle": "a", **ranging}]}


def test_a_scenario_file_with_an_unknown_target_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"unknown vehicle 'e'; known: \['a', 'b', 'c', 'd'\]"):
        scenario_from_mapping(_table(targets=["b", "e"]), "fleet.toml")


def test_a_scenario_file_with_a_period_too_short_for_the_channel_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"period_s too short for the channel.*period_s >= 4\.9 s"):
        scenario_from_mapping(_table(period_s=2.0), "fleet.toml")


def _fleet(duration_s: float) -> Scenario:
    vehicles = tuple(VehicleConfig(n, start=p) for n, p in SPOTS.items())
    return Scenario(
        simulation=SimulationConfig(duration_s=duration_s, seed=4),
        modem=ModemConfig(max_range_m=2000.0, range_sigma_m=0.1),
        vehicle=vehicles,
        ranging=tuple(RangingConfig(n) for n in SPOTS),
    )


def test_a_four_vehicle_fleet_ranges_every_pair_on_schedule() -> None:
    records: list[Message] = []
    sim = Simulation(_fleet(duration_s=285.0))
    sim.run(records.append)
    ranges = [r for r in records if isinstance(r, RangeMeasurement)]
    # 3.567 s slots (at 2 km), a 14.27 s frame: 20 frames end at 285.3 s and the last ping (d's, at
    # 281.8 s) is back before 285 s: 20 pings per vehicle, 7, 7 and 6 to its three targets in turn.
    by_pair = Counter((r.src, r.dst) for r in ranges)
    assert set(by_pair) == {(a, b) for a, b in itertools.permutations(SPOTS, 2)}
    assert sorted(by_pair.values()) == [6] * 4 + [7] * 8
    assert sum(by_pair.values()) == 80
    assert [s.sent for _, s in sim.ranging] == [20, 20, 20, 20]
    # TDMA: no ping ever waits for the channel, and every range is the true distance to 0.5 m.
    assert not [e for e in records if isinstance(e, CommsEvent) and e.kind == "queued"]
    for r in ranges:
        (na, ea), (nb, eb) = SPOTS[r.src], SPOTS[r.dst]
        assert r.range_m == pytest.approx(((na - nb) ** 2 + (ea - eb) ** 2) ** 0.5, abs=0.5)


def test_the_bundled_fleet_is_eight_vehicles_with_1_to_3_percent_drift() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "fleet-8.toml")
    plans = scenario.ranging_plans()
    assert len(scenario.vehicle) == len(plans) == 8
    assert scenario.simulation.duration_s == 6 * 3600.0
    # 2 x (0.2 s + 2000 m / 1500 m/s) + 0.5 s = 3.567 s slots in a 28.53 s frame.
    assert plans[0].period_s == pytest.approx(8 * (0.4 + 2 * 2000.0 / 1500.0 + 0.5))
    rates = [steady_error_rate_percent_dt(v.nav_error) for v in scenario.vehicle]
    assert all(1.0 <= r <= 3.0 for r in rates)


def test_a_subset_keeps_the_ranging_among_the_vehicles_kept() -> None:
    pair = _fleet(60.0).subset(["a", "c"])
    plans = pair.ranging_plans()
    assert [(p.vehicle, p.targets) for p in plans] == [("a", ("c",)), ("c", ("a",))]
    assert plans[0].period_s == pytest.approx(2 * (0.4 + 2 * 2000.0 / 1500.0 + 0.5))
    with pytest.raises(ConfigError, match="subset: unknown vehicle 'x'"):
        _fleet(60.0).subset(["a", "x"])

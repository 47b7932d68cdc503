"""The simulation loop end to end: DR error, missions, dead zones, determinism, the procedure."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.io.missionlog import read_mission_log
from coopnav.messages import CommsEvent, GroundTruth, Message, NavSample, RangeMeasurement, RelativeEstimate
from sim.cli_run import simulate
from sim.engine import Simulation
from sim.modem import DeadZone, ModemConfig
from sim.navigation import NavErrorConfig
from sim.scenario import SCENARIOS_DIR, LeaderConfig, Scenario, SimulationConfig, VehicleConfig, load_scenario
from sim.vehicle import VehicleParams

STRAIGHT = str(SCENARIOS_DIR / "missions" / "straight-leg.toml")


def _leader(**nav: float) -> VehicleConfig:
    return VehicleConfig(
        "lv", "leader", dynamics=VehicleParams(max_speed_mps=1.5),
        nav_error=NavErrorConfig(**nav), leader=LeaderConfig(mission=STRAIGHT),
    )  # fmt: skip


def _run(scenario: Scenario) -> tuple[Simulation, list[Message]]:
    sim = Simulation(scenario)
    records: list[Message] = []
    sim.summaries = sim.run(records.append)  # type: ignore[attr-defined]
    return sim, records


def test_a_compass_bias_gives_its_error_rate_over_a_long_straight_leg() -> None:
    scenario = Scenario(simulation=SimulationConfig(duration_s=3600.0), vehicle=(_leader(compass_bias_deg=1.5),))
    sim, _ = _run(scenario)
    (summary,) = sim.summaries  # type: ignore[attr-defined]
    # 2 sin(0.75 deg) = 2.618 %DT: the chord between the true and the believed course.
    assert summary.configured_rate_percent_dt == pytest.approx(2.618, abs=1e-3)
    assert summary.error_rate_percent_dt == pytest.approx(2.618, abs=0.1)
    assert summary.distance_m == pytest.approx(1.5 * 3600.0, rel=0.01)


def test_without_nav_error_dr_equals_truth() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-raster.toml").with_overrides(duration_s=300.0)
    _, records = _run(scenario)
    truth = [r for r in records if isinstance(r, GroundTruth)]
    nav = [r for r in records if isinstance(r, NavSample)]
    worst = max(math.hypot(g.north - n.north, g.east - n.east) for g, n in zip(truth, nav, strict=True))
    # Truth and DR integrate the same motion separately: each of the duration / dt steps rounds a
    # sine or cosine (LIBM_ULPS), the step's products and the running sum, on positions up to the
    # raster's extent; twice that for the two (1.9 nm here; measured 2e-14 m; any DR error
    # without nav error, a default bias say, is metres).
    steps = round(scenario.simulation.duration_s / scenario.simulation.dt_s)
    extent = max(max(abs(g.north), abs(g.east)) for g in truth)
    assert worst <= 2.0 * float_tolerance(extent, steps * (LIBM_ULPS + 3))


def test_the_leader_reaches_every_waypoint_of_the_21_leg_raster() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-raster.toml").with_overrides(duration_s=1900.0)
    sim, _ = _run(scenario)
    lv = sim.vehicles[0]
    assert lv.behaviour.legs_completed == 21  # type: ignore[attr-defined]
    assert lv.behaviour.state == "done"
    last = lv.behaviour.mission.waypoints[-1]  # type: ignore[attr-defined]
    assert math.hypot(lv.state.north - last.north, lv.state.east - last.east) < 10.0


def test_a_dead_zone_after_leg_4_delivers_nothing() -> None:
    base = load_scenario(SCENARIOS_DIR / "thesis-raster-dead-zone.toml").with_overrides(duration_s=900.0)
    _, records = _run(base)
    events = [r for r in records if isinstance(r, CommsEvent)]
    opened = [e for e in events if e.kind == "dead_zone_opened"]
    assert len(opened) == 1
    t0 = opened[0].t
    inside = [e for e in events if t0 <= e.t < t0 + 60.0 and e.kind == "delivered"]
    assert inside == []
    assert any(e.kind == "lost_dead_zone" for e in events)
    assert any(e.kind == "delivered" and e.t >= t0 + 60.0 for e in events)


def test_same_seed_same_log_bytes_and_different_seed_differs(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIOS_DIR / "long-drift.toml").with_overrides(duration_s=600.0)
    simulate(scenario, tmp_path / "a", show_progress=False, log_format="jsonl")
    simulate(scenario, tmp_path / "b", show_progress=False, log_format="jsonl")
    simulate(scenario.with_overrides(seed=2), tmp_path / "c", show_progress=False, log_format="jsonl")
    a, b, c = ((tmp_path / d / "mission.jsonl").read_bytes() for d in "abc")
    assert a == b
    assert a != c
    assert (tmp_path / "a" / "report_fv.csv").read_text() == (tmp_path / "b" / "report_fv.csv").read_text()


def test_the_scripted_follower_estimates_the_relative_error(tmp_path: Path) -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-correction.toml")
    lv, fv = scenario.vehicle
    small = (
        dataclasses.replace(lv, nav_error=NavErrorConfig(compass_bias_deg=-0.5)),
        dataclasses.replace(fv, nav_error=NavErrorConfig(compass_bias_deg=0.5)),
    )
    simulate(dataclasses.replace(scenario, vehicle=small), tmp_path, show_progress=False, log_format="jsonl")
    log = read_mission_log(tmp_path / "mission.jsonl")
    truth = {
        v: np.array([(r.t, r.north, r.east) for r in log.of_type(GroundTruth) if r.vehicle == v]) for v in ("lv", "fv")
    }
    dr = {v: np.array([(r.t, r.north, r.east) for r in log.of_type(NavSample) if r.vehicle == v]) for v in ("lv", "fv")}

    def error(v: str, t: float) -> np.ndarray:
        return np.array([np.interp(t, truth[v][:, 0], truth[v][:, k] - dr[v][:, k]) for k in (1, 2)])

    estimates = log.of_type(RelativeEstimate)
    assert len(estimates) >= 2
    for e in estimates:
        true_cf = error("lv", e.t) - error("fv", e.t)
        assert float(np.hypot(*(e.offset - true_cf))) < 5.0
        assert float(np.hypot(*true_cf)) > 40.0  # there was an error worth correcting
    assert len(log.of_type(RangeMeasurement)) >= 4
    assert log.metadata["vehicles"]["lv"]["configured_rate_percent_dt"] == pytest.approx(0.873, abs=1e-3)


def test_packet_loss_and_spurious_ranges_reach_the_log() -> None:
    modem = ModemConfig(loss_probability=0.5, dead_zones=(DeadZone(start_s=100.0, duration_s=50.0),))
    scenario = dataclasses.replace(
        load_scenario(SCENARIOS_DIR / "thesis-correction.toml").with_overrides(duration_s=400.0), modem=modem
    )
    _, records = _run(scenario)
    kinds = {e.kind for e in records if isinstance(e, CommsEvent)}
    assert {"sent", "delivered", "lost", "lost_dead_zone"} <= kinds

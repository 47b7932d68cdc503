"""coopnav.pipeline.fleet: N vehicles smoothed together recover the truth and beat their DR."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from coopnav.errors import CoopnavError
from coopnav.estimators.parts import RobustKernel
from coopnav.eval import Truth
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement
from coopnav.pipeline.fleet import fleet_config, score_fleet, smooth_fleet
from coopnav.trajectory import Trajectory
from sim.engine import Simulation
from sim.scenario import SCENARIOS_DIR, load_scenario

#: Start (north, east), heading (deg), turn rate (deg/s) and compass bias (deg; they sum to 0,
#: so the heading priors' pull on the fleet's common rotation cancels).
FLEET = {
    "a": ((0.0, 0.0), 0.0, 0.2, 1.0),
    "b": ((80.0, 40.0), 90.0, -0.3, -1.5),
    "c": ((-30.0, 120.0), 200.0, 0.1, 0.5),
}
SPEED_MPS = 1.5
DURATION_S = 600
RANGE_EVERY_S = 5


def _synthetic() -> list[Message]:
    """Noiseless: DR is each true track turned about its start by its compass bias; ranges exact."""
    pairs = [("a", "b"), ("b", "c"), ("c", "a")]
    true: dict[str, list[tuple[float, float, float]]] = {}
    for name, ((n0, e0), h0, rate, _) in FLEET.items():
        hs = np.radians(h0 + rate * np.arange(DURATION_S + 1))
        ns = n0 + np.concatenate([[0.0], np.cumsum(SPEED_MPS * np.cos(hs[:-1]))])
        es = e0 + np.concatenate([[0.0], np.cumsum(SPEED_MPS * np.sin(hs[:-1]))])
        true[name] = list(zip(ns.tolist(), es.tolist(), hs.tolist(), strict=True))
    records: list[Message] = []
    for t in range(DURATION_S + 1):
        for name, ((n0, e0), _, _, bias_deg) in FLEET.items():
            n, e, h = true[name][t]
            b = math.radians(bias_deg)
            dn, de = n - n0, e - e0
            dr_n, dr_e = n0 + dn * math.cos(b) - de * math.sin(b), e0 + dn * math.sin(b) + de * math.cos(b)
            records.append(GroundTruth(float(t), name, n, e, 5.0, h))
            records.append(NavSample(float(t), name, dr_n, dr_e, 5.0, h + b, SPEED_MPS))
        if t % RANGE_EVERY_S == 0 and t > 0:
            src, dst = pairs[(t // RANGE_EVERY_S) % len(pairs)]
            (na, ea, _), (nb, eb, _) = true[src][t], true[dst][t]
            records.append(RangeMeasurement(float(t), src, dst, math.hypot(na - nb, ea - eb), 0.01))
    return records


def test_a_noiseless_three_vehicle_log_gives_back_the_truth() -> None:
    result = smooth_fleet(_synthetic(), dataclasses.replace(fleet_config(), robust=RobustKernel("none")))
    assert set(result.scores) == set(FLEET)
    assert result.ranges_used == result.ranges_in_log == DURATION_S // RANGE_EVERY_S
    for s in result.scores.values():
        # DR is up to 2.6 %DT off (900 m travelled); the graph puts every vehicle back to a millimetre.
        assert s.dr.max > 5.0
        assert s.raw.max < 2e-3
        assert s.aligned.rmse < 1e-3
    assert result.alignment is not None
    assert abs(result.alignment.theta) < 1e-5


def test_a_short_noisy_simulated_fleet_smooths_better_than_its_dr() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "fleet-8.toml").subset(["auv1", "auv2", "auv5", "auv6"])
    records: list[Message] = []
    Simulation(scenario.with_overrides(duration_s=1200.0)).run(records.append)
    result = smooth_fleet(records)
    assert set(result.scores) == {"auv1", "auv2", "auv5", "auv6"}
    # Four pingers in 3.57 s slots: 1200 / 3.57 = 336 pings, less the lost (5 % a leg, and with range).
    assert result.ranges_used == result.ranges_in_log
    assert 280 < result.ranges_used <= 337
    dr = np.array([s.dr.rmse for s in result.scores.values()])
    raw = np.array([s.raw.rmse for s in result.scores.values()])
    aligned = np.array([s.aligned.rmse for s in result.scores.values()])
    # DR is 4-10 m RMSE after 20 min. Only the first vehicle's DR origin pins the frame (the
    # others' are unknown by the initial offset), so the raw tracks keep the frame's rotation
    # (1.2-2.2 m measured); aligned, the graph is at about the range noise and the spurious ranges.
    assert np.all(raw < 0.5 * dr)
    assert np.all(aligned < 2.0)
    # One alignment for the whole fleet, the least squares over every vehicle's samples (as many each).
    assert float(np.sum(aligned**2)) <= float(np.sum(raw**2))
    # Every track is given at each DR sample of its vehicle (1 Hz).
    assert all(len(tr.t) == 1201 for tr in result.trajectories.values())


def test_a_log_without_ranges_between_the_vehicles_is_refused() -> None:
    records = [r for r in _synthetic() if not isinstance(r, RangeMeasurement)]
    with pytest.raises(CoopnavError, match=r"no usable range between the vehicles \['a', 'b', 'c'\]"):
        smooth_fleet(records)


def test_scores_interpolate_the_truth_and_are_empty_without_it() -> None:
    traj = Trajectory("a", np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([0.0, 0.0]), np.zeros(2))
    dr = Trajectory.from_rows("a", [[0.0, 0.0, 0.0], [1.0, 4.0, 0.0]])
    assert score_fleet({"a": traj}, Truth({}, {"a": dr})) == ({}, None)
    # Truth at 0 s and 2 s: (0, 0) and (2, 0), so (1, 0) at 1 s: the track is exact, DR 3 m off there.
    truth = Truth({"a": Trajectory.from_rows("a", [[0.0, 0.0, 0.0], [2.0, 2.0, 0.0]])}, {"a": dr})
    scores, _ = score_fleet({"a": traj}, truth)
    assert scores["a"].raw.max == pytest.approx(0.0, abs=1e-12)
    assert scores["a"].dr.max == pytest.approx(3.0)
    assert scores["a"].dr.rmse == pytest.approx(math.sqrt(9.0 / 2.0))
    assert (scores["a"].samples, scores["a"].unscored) == (2, 0)


def test_a_vehicle_whose_truth_stops_early_is_scored_only_inside_it() -> None:
    """Truth held past its end would score the drifted tail against a stale point; it is left out, counted."""
    records = _synthetic()
    cut = [r for r in records if not (isinstance(r, GroundTruth) and r.vehicle == "b" and r.t > 400.0)]
    result = smooth_fleet(cut, dataclasses.replace(fleet_config(), robust=RobustKernel("none")))
    full = smooth_fleet(records, dataclasses.replace(fleet_config(), robust=RobustKernel("none")))
    b, b_full = result.scores["b"], full.scores["b"]
    # 1 Hz DR from 0 s to 600 s: 401 samples in [0, 400] s, 200 after.
    assert (b.samples, b.unscored) == (401, 200)
    assert (full.scores["b"].samples, full.scores["b"].unscored) == (601, 0)
    assert (result.scores["a"].samples, result.scores["a"].unscored) == (601, 0)
    # The graph's tracks are the same (truth is no input); only b's scoring window shrank.
    np.testing.assert_array_equal(result.trajectories["b"].positions, full.trajectories["b"].positions)
    # DR error grows with distance, so b's DR RMSE over the first 400 s is well below the whole run's.
    assert b.dr.rmse < 0.8 * b_full.dr.rmse
    assert b.dr.final < b_full.dr.final
    # Held truth would have scored the tail against b's position at 400 s: hundreds of metres off.
    assert b.raw.max < 2e-3


def test_score_fleet_needs_the_vehicle_s_dr() -> None:
    traj = Trajectory("a", np.array([0.0, 1.0]), np.zeros(2), np.zeros(2), np.zeros(2))
    truth = Truth({"a": Trajectory.from_rows("a", [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])}, {})
    assert score_fleet({"a": traj}, truth) == ({}, None)

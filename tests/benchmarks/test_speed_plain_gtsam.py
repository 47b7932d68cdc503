"""benchmarks.plain_gtsam builds and solves the graph coopnav builds: same factors, initial error, optimum."""

from __future__ import annotations

import math
from pathlib import Path

import gtsam
import numpy as np
import pytest
from tolerances import float_tolerance, solver_tolerance

from benchmarks import plain_gtsam, speed_plain
from benchmarks.speed_fleet_logs import FleetSpec, fleet_messages
from benchmarks.speed_logs import LogSpec, generate
from coopnav.estimators.graph import FleetGraph, GraphConfig, PairGraph
from coopnav.estimators.graph.polish import tight_lm
from coopnav.estimators.graph.relative import relative_estimate
from coopnav.estimators.protocol import Pair
from coopnav.io.log import read_log
from coopnav.messages import RangeMeasurement

#: Six minutes: 24 ranges, 2 x 25 nodes.
HOURS = 0.1
RANGES = 24
#: Each range factor and odometry factor's error is a handful of operations on its whitened terms.
OPS_PER_FACTOR = 16


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plain") / "tiny.bag"
    speed_plain.write_bag(generate(LogSpec(hours=HOURS)).stream(truth=True), path)
    return path


def _rule(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> tuple[float, float, float]:
    params = tight_lm()
    return float(graph.error(values)), params.getRelativeErrorTol(), params.getAbsoluteErrorTol()


def _same_graph(ours: gtsam.NonlinearFactorGraph, solution: gtsam.Values, plain: plain_gtsam.Result,
                sigma_m: float) -> float:  # fmt: skip
    """Assert the plain graph is ours; the position tolerance of two solutions."""
    n = int(plain.graph.factors.size())
    assert ours.size() == n
    # Our factors at the plain script's starting values (the DR poses, under the same keys).
    initial = plain.initial_error
    rounding = float_tolerance(initial, n * OPS_PER_FACTOR)
    assert ours.error(plain.graph.initial) == pytest.approx(initial, rel=0.0, abs=rounding)
    tol = solver_tolerance(sigma_m, *_rule(ours, solution), n_terms=n, solutions=2)
    assert sorted(solution.keys()) == sorted(plain.values.keys())
    for key in plain.values.keys():  # noqa: SIM118 (gtsam.Values iterates no keys)
        a, b = solution.atPose2(key), plain.values.atPose2(key)
        assert math.hypot(a.x() - b.x(), a.y() - b.y()) <= tol
    return tol


def test_the_pair_graph_is_coopnavs(bag: Path) -> None:
    cfg = GraphConfig(pair=Pair(fv="fv", lv="lv"), calibrate="off")
    plain = plain_gtsam.smooth(bag, speed_plain.plain_settings(cfg, "fv", ("lv", "fv")))
    assert plain.times.size == RANGES
    assert plain.graph.factors.size() == 2 + 2 * RANGES + RANGES  # priors, odometry, ranges
    est = PairGraph(cfg)
    log = read_log(bag)
    for msg in log.records:
        est.add(msg)
    est.finalize()
    solution = est.core.solution()
    keys = [k for c in est.core.chains.values() for k in c.keys]
    sigma_m = max(math.sqrt(float(np.linalg.eigvalsh(est.core.solver.joint_covariance([k])[:2, :2]).max()))
                  for k in keys)  # fmt: skip
    tol = _same_graph(est.factors(), solution, plain, sigma_m)
    tracks = (("lv", est.inputs.lv), ("fv", est.inputs.fv))
    ours = [relative_estimate(est.core, solution, tracks, float(t)) for t in plain.times]
    np.testing.assert_allclose([e.offset for e in ours], plain.offsets, rtol=0.0, atol=2.0 * tol)
    # The covariance is the same marginal at two linearisation points ``tol`` apart: a range
    # factor's direction turns by tol / range there, the two ends' by twice that.
    spec = LogSpec(hours=HOURS)
    slant = min(m.range_m for m in log.records if isinstance(m, RangeMeasurement))
    rtol = 2.0 * tol / math.sqrt(slant**2 - (spec.fv_depth_m - spec.lv_depth_m) ** 2)
    covs = np.array([np.reshape(e.covariance, (2, 2)) for e in ours])
    np.testing.assert_allclose(covs, plain.covariances, rtol=rtol, atol=rtol * float(np.abs(covs).max()))


def test_the_fleet_graph_is_coopnavs(bag: Path) -> None:
    cfg = speed_plain.held_fleet_config()
    plain = plain_gtsam.smooth(bag, speed_plain.plain_settings(cfg, cfg.pair.fv, None))
    assert plain.times.size == 0  # the fleet view reports no covariance
    graph = FleetGraph(cfg)
    for msg in read_log(bag).records:
        graph.add(msg)
    graph.flush()
    graph.finalize()
    keys = [k for c in graph.core.chains.values() for k in c.keys]
    sigma_m = max(math.sqrt(float(np.linalg.eigvalsh(graph.core.solver.joint_covariance([k])[:2, :2]).max()))
                  for k in keys)  # fmt: skip
    _same_graph(graph.graph(), graph.solution(), plain, sigma_m)
    # The plain tracks are coopnav smooth --fleet's: the same formula at every DR sample (from
    # the same solution, they agree to rounding; from its own, within the solver's tolerance).
    log = plain_gtsam.read_bag(bag)
    ours = plain_gtsam.tracks(log, plain.graph, graph.solution())
    assert sorted(plain.tracks) == sorted(ours) == sorted(graph.core.chains)
    for vehicle, got in ours.items():
        want = graph.trajectory(vehicle, log.tracks[vehicle].t)
        assert plain.tracks[vehicle].shape == got.shape == (log.tracks[vehicle].t.size, 3)
        scale = float(np.abs(np.stack([want.north, want.east])).max())
        np.testing.assert_allclose(got[:, :2], np.stack([want.north, want.east], axis=1), rtol=0.0,
                                   atol=float_tolerance(scale, OPS_PER_FACTOR))  # fmt: skip
        turn = np.remainder(got[:, 2] - want.heading + math.pi, math.tau) - math.pi
        np.testing.assert_allclose(turn, 0.0, rtol=0.0, atol=float_tolerance(math.pi, OPS_PER_FACTOR))


def test_the_plain_graph_refuses_what_it_does_not_model() -> None:
    with pytest.raises(ValueError, match="Cauchy kernel, one DR noise"):
        speed_plain.plain_settings(GraphConfig(odometry_scale={"lv": 0.01}), "fv", None)


def test_the_fleet_log_has_its_rates_and_round_robin() -> None:
    spec = FleetSpec(hours=0.05, vehicles=4, dr_rate_hz=2.0, range_every=4)
    msgs = list(fleet_messages(spec))
    samples = round(0.05 * 3600 * 2.0) + 1
    ranges = [m for m in msgs if isinstance(m, RangeMeasurement)]
    assert len(msgs) == 2 * 4 * samples + (samples - 1) // 4
    # One range at a time, the six pairs in turn.
    assert [(r.src, r.dst) for r in ranges[:7]] == [
        ("auv1", "auv2"), ("auv1", "auv3"), ("auv1", "auv4"), ("auv2", "auv3"), ("auv2", "auv4"),
        ("auv3", "auv4"), ("auv1", "auv2"),
    ]  # fmt: skip
    assert FleetSpec().vehicles == 5

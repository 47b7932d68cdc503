"""Tests for coopnav.estimators.graph.fleet: a synthetic fleet of three vehicles and two beacons.

Each vehicle drives a circle at its own rate; its DR is the truth turned about
its start by a compass bias, so every DR increment in the body frame is exact
and the bias is each origin's heading error. Ranges are exact (optionally with
a constant bias on some links or a common scale error). With the origins'
positions known and ranges to two beacons and between vehicles, the graph's
minimum is the truth up to the heading prior's small pull.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gtsam
import numpy as np
import pytest
from tolerances import LIBM_ULPS, forward_difference_tolerance, solver_tolerance

from coopnav.errors import ConfigError, EstimatorError
from coopnav.estimators.graph import FleetGraph, GraphConfig
from coopnav.estimators.graph.config import Calibrate, ScaleUnknown
from coopnav.estimators.graph.factors import custom_range_factor, link_name
from coopnav.estimators.graph.polish import tight_lm
from coopnav.estimators.parts import Mode, RangeModel, RobustKernel, SolverConfig
from coopnav.frames import FloatArray, rotate
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, StatusReport
from coopnav.models.drift import DriftPrior

MODES: list[Mode] = ["batch", "isam2", "fixed-lag"]
BEACONS = {"b0": (0.0, 0.0), "b1": (120.0, 40.0)}
#: name -> (circle centre, radius, period, compass bias in deg)
VEHICLES = {
    "v1": ((20.0, 30.0), 30.0, 240.0, 2.0),
    "v2": ((80.0, -10.0), 40.0, -300.0, -3.0),
    "v3": ((60.0, 60.0), 25.0, 200.0, 1.5),
}
DURATION_S = 200
#: The forward-difference step of the Jacobian check (m, rad and unitless alike).
DIFF_STEP = 1e-6
RANGE_EVERY_S = 5


@dataclass(frozen=True)
class Fleet:
    bias_m: dict[str, float] = field(default_factory=dict)  # link -> constant range bias
    scale: float = 0.0
    vehicles: tuple[str, ...] = ("v1", "v2", "v3")
    beacons: bool = True
    link_scale: dict[str, float] = field(default_factory=dict)  # link -> its own scale (else ``scale``)
    noise_m: float = 0.0  # white range noise (seeded), stated as the ranges' sigma when > 0
    seed: int = 0
    dr_scale: dict[str, float] = field(default_factory=dict)  # vehicle -> its DR's odometry scale error


def truth_of(name: str, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    centre, radius, period, _ = VEHICLES[name]
    w = 2.0 * math.pi / period
    pos = np.array(centre) + radius * np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)
    vel = radius * w * np.stack([-np.sin(w * t), np.cos(w * t)], axis=-1)
    return pos, vel


def stream(fleet: Fleet) -> tuple[list[Message], dict[str, FloatArray]]:
    t = np.arange(0, DURATION_S + 1, 1.0)
    msgs: list[Message] = []
    truth = {}
    rng = np.random.default_rng(fleet.seed)
    for name in fleet.vehicles:
        pos, vel = truth_of(name, t)
        truth[name] = pos
        beta = math.radians(VEHICLES[name][3])
        gain = 1.0 + fleet.dr_scale.get(name, 0.0)  # its DR distance reads (1 + s) times the true one
        dr = pos[0] + gain * rotate(pos - pos[0], beta)
        heading = np.arctan2(vel[:, 1], vel[:, 0]) + beta
        speed = gain * np.hypot(vel[:, 0], vel[:, 1])
        for ti, p, h, s, g in zip(t.tolist(), dr.tolist(), heading.tolist(), speed.tolist(), pos.tolist(), strict=True):
            msgs.append(NavSample(ti, name, p[0], p[1], 0.0, h, s))
            msgs.append(GroundTruth(ti, name, g[0], g[1], 0.0, h - beta))
    for i, ti in enumerate(t.tolist()):
        if ti == 0 or int(ti) % RANGE_EVERY_S:
            continue
        pairs = [(v, b, truth[v][i], np.array(BEACONS[b])) for v in fleet.vehicles for b in BEACONS if fleet.beacons]
        names = fleet.vehicles
        pairs += [(a, b, truth[a][i], truth[b][i]) for j, a in enumerate(names) for b in names[j + 1 :]]
        for a, b, pa, pb in pairs:
            link = link_name(a, b)
            r = float(np.linalg.norm(pa - pb)) * (1.0 + fleet.link_scale.get(link, fleet.scale))
            r += fleet.bias_m.get(link, 0.0) + (float(rng.normal(0.0, fleet.noise_m)) if fleet.noise_m else 0.0)
            msgs.append(RangeMeasurement(ti, a, b, r, fleet.noise_m or 0.1))
    msgs.sort(key=lambda m: (m.t, isinstance(m, RangeMeasurement)))  # type: ignore[union-attr]
    return msgs, truth


def solve(
    msgs: list[Message],
    solver: SolverConfig,
    ranges: RangeModel | None = None,
    scale_unknown: ScaleUnknown = "off",
    calibrate: Calibrate = "off",
) -> FleetGraph:
    # Calibration off unless asked: these tests compare the solvers on the one stated problem.
    cfg = GraphConfig(
        calibrate=calibrate,
        solver=solver,
        beacons=BEACONS,
        robust=RobustKernel("none"),
        prior=DriftPrior(origin_sigma_m=0.01, offset_sigma_m=0.01),  # surveyed starts
        ranges=ranges or RangeModel(),
        scale_unknown=scale_unknown,  # "off": the scales held (the default makes each vehicle's an unknown)
    )
    graph = FleetGraph(cfg)
    for m in msgs:
        graph.add(m)
    graph.finalize()
    return graph


def worst_error(graph: FleetGraph, truth: dict[str, FloatArray]) -> float:
    t = np.arange(0, DURATION_S + 1, 1.0)
    return max(float(np.max(np.hypot(*(graph.trajectory(v, t).positions - truth[v]).T))) for v in truth)


@pytest.fixture(scope="module")
def exact() -> tuple[list[Message], dict[str, FloatArray]]:
    return stream(Fleet())


@pytest.mark.parametrize("mode", MODES)
def test_every_mode_recovers_the_truth(mode: Mode, exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    msgs, truth = exact
    graph = solve(msgs, SolverConfig(mode=mode, lag_s=60.0))
    assert worst_error(graph, truth) < 0.02
    assert graph.ranges_used == (DURATION_S // RANGE_EVERY_S) * (3 * 2 + 3)
    assert graph.unused == {"GroundTruth": 3 * (DURATION_S + 1)}
    # The compass bias is found: each keyframe heading is the true one.
    for v in truth:
        track = graph.trajectory(v)
        _, vel = truth_of(v, track.t)
        err = np.angle(np.exp(1j * (track.heading - np.arctan2(vel[:, 1], vel[:, 0]))))
        assert float(np.max(np.abs(err))) < math.radians(0.05)


def test_batch_equals_isam2(exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    msgs, _ = exact
    batch = solve(msgs, SolverConfig(mode="batch"))
    isam2 = solve(msgs, SolverConfig(mode="isam2", update_every=7, start_ranges=20))
    # Both are polished (polish's rule; isam2 in finalize), so each is within sigma * sqrt(2 dJ) of
    # the minimum (``tolerances``); the exact ranges leave J = 0.85, where the absolute rule (1e-12)
    # is the larger one. Node sigmas 42 mm and 1.3 mrad give 0.12 um and 3.6 nrad for the two
    # (measured 3.6e-12 m and 9e-14 rad); iSAM2 one relinearisation short is metres off.
    values = batch.core.solution()
    poses = [k for v in ("v1", "v2", "v3") for k in batch.core.chains[v].keys]
    marginals = [batch.core.solver.joint_covariance([k]) for k in poses]
    sigma_m = max(math.sqrt(float(np.linalg.eigvalsh(c[:2, :2]).max())) for c in marginals)
    sigma_rad = max(math.sqrt(float(c[2, 2])) for c in marginals)
    params = tight_lm()
    rule = (float(batch.core.factors().error(values)), params.getRelativeErrorTol(), params.getAbsoluteErrorTol())
    n = int(batch.core.factors().size())
    position_tol = solver_tolerance(sigma_m, *rule, n_terms=n, solutions=2)
    heading_tol = solver_tolerance(sigma_rad, *rule, n_terms=n, solutions=2)
    for v in ("v1", "v2", "v3"):
        a, b = batch.trajectory(v), isam2.trajectory(v)
        np.testing.assert_allclose(a.positions, b.positions, rtol=0.0, atol=position_tol)
        np.testing.assert_allclose(a.heading, b.heading, rtol=0.0, atol=heading_tol)


def test_constant_range_biases_recovered() -> None:
    biases = {link_name("v1", "b0"): 1.5, link_name("v2", "v3"): -0.8}
    msgs, truth = stream(Fleet(bias_m=biases))
    graph = solve(msgs, SolverConfig(mode="batch"), RangeModel(bias=True))
    est = graph.result().biases_m
    assert len(est) == 6 + 3  # every link
    for link, b in est.items():
        assert b == pytest.approx(biases.get(link, 0.0), abs=0.01)
    assert worst_error(graph, truth) < 0.05
    sigmas = graph.unknown_sigmas()
    assert set(sigmas) == set(est)
    assert all(0.0 < s < 0.1 for s in sigmas.values())


def test_range_scale_recovered() -> None:
    msgs, truth = stream(Fleet(scale=0.05))
    graph = solve(msgs, SolverConfig(mode="isam2", update_every=10), RangeModel(scale=True))
    assert graph.result().range_scale == pytest.approx(0.05, abs=1e-4)
    assert worst_error(graph, truth) < 0.05


def test_two_vehicles_without_beacons_are_a_fleet() -> None:
    msgs, truth = stream(Fleet(vehicles=("v1", "v2"), beacons=False))
    graph = solve(msgs, SolverConfig(mode="batch"))
    assert graph.vehicles == ("v1", "v2")
    assert worst_error(graph, truth) < 0.05


def test_trajectory_between_keyframes_follows_dr(exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    msgs, _ = exact
    graph = solve(msgs, SolverConfig(mode="batch"))
    track = graph.trajectory("v2", [0.0, 2.5, 7.0, 200.0])
    pos, _ = truth_of("v2", np.array([0.0, 2.5, 7.0, 200.0]))
    # 2.5 s is interpolated DR (a chord of the circle), so cm-level; the others sit on samples.
    np.testing.assert_allclose(track.positions[[0, 2, 3]], pos[[0, 2, 3]], atol=0.02)
    assert float(np.linalg.norm(track.positions[1] - pos[1])) < 0.05


def test_covariance_on_request(exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    msgs, _ = exact
    modes: tuple[Mode, ...] = ("batch", "isam2")
    for mode in modes:
        graph = solve(msgs[: len(msgs) // 4], SolverConfig(mode=mode))
        cov = graph.pose_covariance("v1", 50.0)
        assert cov.shape == (3, 3)
        assert np.all(np.linalg.eigvalsh(cov) > 0.0)
        assert float(np.sqrt(cov[0, 0])) < 0.1


def test_late_and_early_ranges_counted(exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    msgs, _ = exact
    graph = FleetGraph(GraphConfig(beacons=BEACONS))
    for m in msgs[:200]:
        graph.add(m)
    used = graph.ranges_used
    graph.add(RangeMeasurement(1.0, "v1", "b0", 30.0, 0.1))  # older than v1's newest node
    graph.add(RangeMeasurement(-5.0, "v2", "b1", 30.0, 0.1))  # before v2's DR origin
    late, early = graph.unused["range older than a node"], graph.unused["range before DR origin"]
    assert (late, early, graph.ranges_used) == (1, 1, used)
    assert graph.add(RangeMeasurement(10.0, "v1", "ghost", 30.0, 0.1))  # a vehicle never seen: waits
    assert graph.pending == 1
    with pytest.raises(EstimatorError, match="'b0' is a fixed beacon"):
        graph.add(NavSample(1.0, "b0", 0.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(EstimatorError, match="'nobody' has no keyframes"):
        graph.trajectory("nobody")


def test_add_says_a_refused_range_is_not_used(exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    msgs, _ = exact
    graph = FleetGraph(GraphConfig(beacons=BEACONS))
    for m in msgs[:200]:
        graph.add(m)
    assert not graph.add(RangeMeasurement(1.0, "v1", "b0", 30.0, 0.1))  # older than v1's newest node
    assert not graph.add(RangeMeasurement(-5.0, "v2", "b1", 30.0, 0.1))  # before v2's DR origin


def test_custom_factor_jacobians_match_numerical() -> None:
    noise = gtsam.noiseModel.Isotropic.Sigma(1, 1.0)
    values = gtsam.Values()
    values.insert(0, gtsam.Pose2(3.0, -4.0, 0.7))
    values.insert(1, gtsam.Pose2(-20.0, 15.0, -2.0))
    values.insert(2, np.array([10.0, 12.0]))
    values.insert(3, 0.4)
    values.insert(4, 0.03)
    for b, is_pose in ((1, True), (2, False)):
        factor = custom_range_factor(noise, 0, b, is_pose, 30.0, 3, 4)
        jac = factor.linearize(values).jacobian()[0]
        # Forward differences of a (1 + scale) * distance + bias - range residual: its curvature
        # along any step is at most (1 + scale) / distance (bias and scale enter linearly); each
        # evaluation rounds the retract (a sine and a cosine, four products and sums), the
        # distance (six) and the scale and bias (two) on values up to the distance plus the 30 m
        # range (``tolerances``: 0.45-0.55 um; measured 17 and 28 nm; a wrong sign or a missing
        # (1 + scale) factor is 0.03 to 1 off).
        end = values.atPose2(b).translation() if is_pose else values.atVector(b)
        distance = float(np.linalg.norm(values.atPose2(0).translation() - end))
        curvature = (1.0 + abs(values.atDouble(4))) / distance
        tol = forward_difference_tolerance(DIFF_STEP, distance + 30.0, curvature, n_ops=2 * LIBM_ULPS + 12)
        numeric = []
        for key, dim in ((0, 3), (b, 3 if is_pose else 2), (3, 1), (4, 1)):
            for i in range(dim):
                step = np.zeros(dim)
                step[i] = DIFF_STEP
                vv = gtsam.VectorValues()
                for k, d in ((0, 3), (b, 3 if is_pose else 2), (3, 1), (4, 1)):
                    vv.insert(k, step if k == key else np.zeros(d))
                moved = values.retract(vv)
                numeric.append((factor.unwhitenedError(moved)[0] - factor.unwhitenedError(values)[0]) / DIFF_STEP)
        np.testing.assert_allclose(jac[0], numeric, rtol=0.0, atol=tol)


@pytest.mark.parametrize(
    ("beacons", "match"),
    [
        ({"b": (1.0,)}, r"beacons\['b'\]=\(1.0,\): give"),
        ({"b": (1.0, math.nan)}, r"beacons\['b'\].east=nan m is not a finite"),
    ],
)
def test_config_errors(beacons: dict[str, tuple[float, ...]], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        GraphConfig(beacons=beacons)


def test_status_reports_without_a_plan_make_one_track() -> None:
    graph = FleetGraph()
    for t in range(0, 60, 10):
        assert graph.add(StatusReport(float(t), t + 1.0, "lv", 0.0, 1.5 * t, 5.0, math.pi / 2, 1.5))
    assert len(graph.tracks["lv"]) == 6


def test_each_beacon_has_its_own_survey_sigma(exact: tuple[list[Message], dict[str, FloatArray]]) -> None:
    """``beacon_sigma_by_name`` sets a beacon's prior; the others keep ``beacon_sigma_m``."""
    msgs, _ = exact
    graph = FleetGraph(GraphConfig(beacons=BEACONS, beacon_sigma_m=2e-3, beacon_sigma_by_name={"b1": 0.5}))
    for m in msgs[:200]:
        graph.add(m)
    graph.flush()
    factors = graph.graph()
    priors: list[gtsam.PriorFactorPoint2] = [
        f for f in (factors.at(i) for i in range(factors.size())) if isinstance(f, gtsam.PriorFactorPoint2)
    ]
    by_position = {tuple(float(v) for v in p.prior()): p.noiseModel().sigmas().tolist() for p in priors}
    # The sigmas are stored as given: exact.
    assert by_position == {BEACONS["b0"]: [2e-3, 2e-3], BEACONS["b1"]: [0.5, 0.5]}

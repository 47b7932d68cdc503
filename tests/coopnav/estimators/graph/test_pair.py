"""Tests for coopnav.estimators.graph.PairGraph: the MAP it solves, its modes, kernels, prior and covariance.

Two kinds of data. A parked problem, small enough that its MAP is written
out here as a weighted least squares over the node positions and solved with
a few lines of numpy. And a synthetic mission: the LV runs straight east at
1.5 m/s, the FV circles a point behind it (100-260 m away); each DR is the
truth turned about its start by the compass bias (the drift model without
scale error) and, for the FV, shifted by ``fv_dr_shift``.

The pair view reports only the correction; where a test needs node-level values
(node positions, the graph itself, the covariance-mapping Jacobian) it reads
the view's core (:func:`build`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import gtsam
import numpy as np
import pytest
from tolerances import float_tolerance, solver_tolerance

from coopnav.errors import ConfigError
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.factors import MIN_SIGMA_M
from coopnav.estimators.graph.fixed_lag import MARGINAL_BATCHES
from coopnav.estimators.graph.polish import tight_lm as polish_lm_params
from coopnav.estimators.graph.relative import relative_estimate
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.parts import InitConfig, Kernel, Mode, RangeModel, RobustKernel, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray, rotate
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate
from coopnav.models.drift import DriftPrior

MODES: list[Mode] = ["batch", "isam2", "fixed-lag"]
#: The relative and absolute cost-decrease stopping rule of every mode's final solve (``polish.polish``).
REL_TOL: float = polish_lm_params().getRelativeErrorTol()
ABS_TOL: float = polish_lm_params().getAbsoluteErrorTol()
#: :func:`tight_lm`'s stopping rule: as tight as the cost's rounding allows (``tolerances``).
EXACT_TOL = 1e-15

# --- a synthetic mission ----------------------------------------------------------------------------

LV_SPEED = 1.5
LV_DEPTH, FV_DEPTH = 10.0, 20.0
FV_CENTRE = (-170.0, -60.0)  # the FV's circle centre relative to the LV (north, east)
FV_RADIUS = 80.0
FV_PERIOD_S = 400.0
OUTLIER_M = 80.0


@dataclass(frozen=True)
class Run:
    """One synthetic mission."""

    duration_s: int = 900
    lv_bias_deg: float = 0.0
    fv_bias_deg: float = 0.0
    fv_dr_shift: tuple[float, float] = (3.0, -4.0)  # FV DR minus FV truth at the start
    noise_m: float = 0.0
    sigma_m: float = 0.5
    range_every_s: int = 10
    ranges_until_s: float = math.inf
    nav_every_s: int = 1
    outlier_at: float | None = None  # time of the one range made OUTLIER_M too long
    seed: int = 0


def mission(run: Run) -> tuple[list[Message], FloatArray]:
    """The stream in time order (DR before the range at each time) and the true final correction."""
    t = np.arange(0, run.duration_s + 1, run.nav_every_s, dtype=np.float64)
    w = 2.0 * math.pi / FV_PERIOD_S
    lv = np.stack([np.zeros_like(t), LV_SPEED * t], axis=-1)
    lv_vel = np.stack([np.zeros_like(t), np.full_like(t, LV_SPEED)], axis=-1)
    ring = np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)
    fv = lv + np.array(FV_CENTRE) + FV_RADIUS * ring
    fv_vel = lv_vel + FV_RADIUS * w * np.stack([-ring[:, 1], ring[:, 0]], axis=-1)
    msgs: list[NavSample | RangeMeasurement] = []
    errors = []
    for name, pos, vel, bias_deg, shift, depth in (
        ("lv", lv, lv_vel, run.lv_bias_deg, (0.0, 0.0), LV_DEPTH),
        ("fv", fv, fv_vel, run.fv_bias_deg, run.fv_dr_shift, FV_DEPTH),
    ):
        beta = math.radians(bias_deg)
        dr = pos[0] + np.array(shift) + rotate(pos - pos[0], beta)
        errors.append(pos[-1] - dr[-1])
        heading = np.arctan2(vel[:, 1], vel[:, 0]) + beta
        speed = np.hypot(vel[:, 0], vel[:, 1])
        for ti, p, h, s in zip(t.tolist(), dr.tolist(), heading.tolist(), speed.tolist(), strict=True):
            msgs.append(NavSample(ti, name, p[0], p[1], depth, h, s))
    noise = np.random.default_rng(run.seed).standard_normal(t.size) * run.noise_m
    slant = np.hypot(np.linalg.norm(fv - lv, axis=-1), FV_DEPTH - LV_DEPTH) + noise
    for ti, r in zip(t.tolist(), slant.tolist(), strict=True):
        if 0.0 < ti <= run.ranges_until_s and ti % run.range_every_s == 0:
            msgs.append(RangeMeasurement(ti, "fv", "lv", r + (OUTLIER_M if ti == run.outlier_at else 0.0), run.sigma_m))
    msgs.sort(key=lambda m: (m.t, isinstance(m, RangeMeasurement)))
    stream: list[Message] = list(msgs)
    return stream, np.asarray(errors[0] - errors[1], dtype=np.float64)


#: Each kernel at its textbook 95 %-efficiency width, pinned so the measured numbers below do not
#: move with the library's default kernel.
KERNEL_K: dict[Kernel, float] = {"none": 1.0, "huber": 1.345, "cauchy": 2.3849, "tukey": 4.6851}


def config(
    mode: Mode = "batch",
    kernel: Kernel | None = None,
    *,
    prior: DriftPrior | None = None,
    range_sigma_m: float | None = None,
    lag_s: float | None = None,
) -> GraphConfig:
    """A graph config; ``None`` leaves the library's default (kernel, prior, range sigma, lag)."""
    solver = SolverConfig(mode=mode) if lag_s is None else SolverConfig(mode=mode, lag_s=lag_s)
    return GraphConfig(
        # The parked problem has three ranges: place the LV's track from them.
        init=InitConfig(min_ranges=3),
        solver=solver,
        robust=RobustKernel() if kernel is None else RobustKernel(kernel, KERNEL_K[kernel]),
        ranges=RangeModel(sigma_m=range_sigma_m),
        prior=DriftPrior() if prior is None else prior,
    )


def solve(msgs: list[Message], cfg: GraphConfig) -> PairGraph:
    est = PairGraph(cfg)
    for m in msgs:
        est.add(m)
    return est


@dataclass
class Built:
    """A pair graph with its core and inputs."""

    pair: PairGraph
    core: PoseGraph
    inputs: RelativeInputs

    def ends(self) -> tuple[tuple[str, DrTrack], tuple[str, DrTrack]]:
        return (("lv", self.inputs.lv), ("fv", self.inputs.fv))

    def when(self, t: float | None) -> float:
        return self.core.chains["fv"].times[-1] if t is None else t

    def keys(self, t: float | None) -> list[int]:
        """The LV's and the FV's node at or before ``t`` (default: the newest), as the correction uses them."""
        when = self.when(t)
        return [self.core.chains[v].keys[self.core.chains[v].index(when)] for v in ("lv", "fv")]

    def positions(self, values: gtsam.Values, name: str) -> FloatArray:
        return np.array([values.atPose2(k).translation() for k in self.core.chains[name].keys])

    def correction(self, values: gtsam.Values, t: float | None = None) -> RelativeEstimate:
        return relative_estimate(self.core, values, self.ends(), self.when(t))

    def node_sigma(self) -> float:
        """The largest one-sigma of any node's position (its marginal's largest eigenvalue)."""
        keys = self.core.solution().keys()
        cov = [self.core.solver.joint_covariance([k])[:2, :2] for k in keys]
        return max(math.sqrt(float(np.linalg.eigvalsh(c).max())) for c in cov)

    def correction_sigma(self) -> float:
        """The reported correction's largest one-sigma."""
        return math.sqrt(float(np.linalg.eigvalsh(self.pair.estimate().cov).max()))

    def bounds(self, rel_tol: float, abs_tol: float, *, solutions: int) -> tuple[float, float]:
        """How far a stopping rule leaves ``(any node, the correction)`` from the minimum (``tolerances``)."""
        cost = float(self.core.factors().error(self.core.solution()))
        n = int(self.core.factors().size())
        node, correction = (
            solver_tolerance(sigma, cost, rel_tol, abs_tol, n_terms=n, solutions=solutions)
            for sigma in (self.node_sigma(), self.correction_sigma())
        )
        return node, correction

    def finalize(self) -> None:
        self.pair.finalize()
        self.core.finalize()


def build(msgs: list[Message], cfg: GraphConfig) -> Built:
    """Feed one stream to a :class:`PairGraph`; its core and inputs give the node-level view."""
    pair = PairGraph(cfg)
    for m in msgs:
        pair.add(m)
    return Built(pair, pair.core, pair.inputs)


def tight_lm(b: Built) -> gtsam.Values:
    """The graph's own minimum, to float precision (LM from the core's solution, tolerances at zero)."""
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(EXACT_TOL)
    params.setAbsoluteErrorTol(EXACT_TOL)
    params.setMaxIterations(500)
    return gtsam.LevenbergMarquardtOptimizer(b.core.factors(), b.core.solution(), params).optimize()


def test_the_mission_obeys_its_sign_convention() -> None:
    msgs, c = mission(Run(lv_bias_deg=2.0, fv_bias_deg=-3.0, duration_s=600))
    ranges = [m for m in msgs if isinstance(m, RangeMeasurement)]
    assert len(ranges) == 60
    last = {m.vehicle: m for m in msgs if isinstance(m, NavSample) and m.t == 600.0}
    d = np.array([last["fv"].north - last["lv"].north, last["fv"].east - last["lv"].east])
    # c = e_LV - e_FV: the true relative position is d - c.
    assert ranges[-1].range_m == pytest.approx(math.hypot(float(np.linalg.norm(d - c)), FV_DEPTH - LV_DEPTH))
    assert float(np.linalg.norm(c)) > 30.0  # the biases make a real correction to find


# --- 1. a parked problem whose MAP is written out here -------------------------------------------
#
# Both vehicles stay at their DR origins, so every odometry increment is zero: its sigmas are the
# FG's floor (1 mm in position; the heading walk does not touch positions), isotropic, so in the
# body frame or not the cost is |p_{i+1} - p_i|^2 / floor^2. Ranges never touch a heading and the
# position priors are isotropic too, so at the MAP every heading stays at its DR value and the
# positions solve the least squares below: two origin priors, six zero increments, three ranges.

PARK_LV, PARK_FV = (0.0, 0.0), (80.0, 60.0)  # DR positions: 100 m apart
PARK_HEADINGS = {"lv": 0.3, "fv": -1.0}
PARK_DEPTHS = {"lv": 5.0, "fv": 15.0}
PARK_HORIZONTAL = (97.0, 103.0, 101.0)  # the three horizontal ranges, at t = 10, 20, 30 s
PARK_SIGMA_M = 1.0
PARK_PRIOR = DriftPrior(origin_sigma_m=2.0, offset_sigma_m=2.0)
#: The LV's origin prior: the gauge's sigma and the initial offset's in quadrature.
PARK_LV_SIGMA_M = PARK_PRIOR.offset_origin_sigmas()[0]
ODOMETRY_FLOOR_M = 1e-3


def parked_stream() -> list[Message]:
    dz = PARK_DEPTHS["fv"] - PARK_DEPTHS["lv"]
    msgs: list[Message] = []
    for t in range(31):
        for name, (n, e) in (("lv", PARK_LV), ("fv", PARK_FV)):
            msgs.append(NavSample(float(t), name, n, e, PARK_DEPTHS[name], PARK_HEADINGS[name], 0.0))
        if t and t % 10 == 0:
            slant = math.hypot(PARK_HORIZONTAL[t // 10 - 1], dz)
            msgs.append(RangeMeasurement(float(t), "fv", "lv", slant, PARK_SIGMA_M))
    return msgs


def _weight(name: Kernel, e: float) -> float:
    """The M-estimator weight ``rho'(e) / e`` of a whitened residual (GTSAM's definitions)."""
    k = KERNEL_K[name]
    if name == "huber":
        return 1.0 if abs(e) <= k else k / abs(e)
    if name == "cauchy":
        return 1.0 / (1.0 + (e / k) ** 2)
    if name == "tukey":
        return (1.0 - (e / k) ** 2) ** 2 if abs(e) <= k else 0.0
    return 1.0


def parked_map(name: Kernel = "none") -> tuple[FloatArray, FloatArray]:
    """Gauss-Newton (reweighted for a kernel) over the 4 + 4 node positions: ``(lv, fv)``, ``(4, 2)`` each."""
    n = len(PARK_HORIZONTAL) + 1
    x = np.concatenate([np.tile(PARK_LV, n), np.tile(PARK_FV, n)]).astype(np.float64)
    for _ in range(1000):
        rows: list[tuple[float, dict[int, float]]] = []
        for base, dr, sigma in ((0, PARK_LV, PARK_LV_SIGMA_M), (2 * n, PARK_FV, PARK_PRIOR.origin_sigma_m)):
            for a in range(2):
                rows.append(((x[base + a] - dr[a]) / sigma, {base + a: 1.0 / sigma}))
                for i in range(1, n):
                    j, h = base + 2 * i + a, base + 2 * (i - 1) + a
                    w = 1.0 / ODOMETRY_FLOOR_M
                    rows.append(((x[j] - x[h]) * w, {j: w, h: -w}))
        for i in range(1, n):
            lv, fv = x[2 * i : 2 * i + 2], x[2 * n + 2 * i : 2 * n + 2 * i + 2]
            u = (lv - fv) / np.linalg.norm(lv - fv)
            e = (float(np.linalg.norm(lv - fv)) - PARK_HORIZONTAL[i - 1]) / PARK_SIGMA_M
            sw = math.sqrt(_weight(name, e))
            jac = {2 * i: u[0], 2 * i + 1: u[1], 2 * n + 2 * i: -u[0], 2 * n + 2 * i + 1: -u[1]}
            rows.append((sw * e, {c: sw * v / PARK_SIGMA_M for c, v in jac.items()}))
        r = np.array([row[0] for row in rows])
        jm = np.zeros((len(rows), x.size))
        for q, (_, entries) in enumerate(rows):
            for c, v in entries.items():
                jm[q, c] = v
        step = np.linalg.lstsq(jm, -r, rcond=None)[0]
        x = x + step
        if float(np.max(np.abs(step))) < 1e-12:
            break
    else:
        raise AssertionError("the hand Gauss-Newton did not converge")
    return x[: 2 * n].reshape(n, 2), x[2 * n :].reshape(n, 2)


def parked_correction(lv: FloatArray, fv: FloatArray) -> FloatArray:
    return np.asarray((lv[-1] - PARK_LV) - (fv[-1] - PARK_FV), dtype=np.float64)


def test_the_hand_problem_uses_the_fg_odometry_floor() -> None:
    assert MIN_SIGMA_M == ODOMETRY_FLOOR_M


def test_batch_is_the_hand_least_squares() -> None:
    lv, fv = parked_map()
    b = build(parked_stream(), config("batch", "none", prior=PARK_PRIOR))
    values = b.core.solution()
    assert b.pair.ranges_used == 3
    assert b.pair.keyframes == values.size() == 8
    # The batch stops by polish's rule, the hand solution at rounding: J = 9.3, node sigma 2.8 m,
    # correction sigma 18.5 m give 12 um and 80 um (measured 2.5e-12 and 5e-13 m; any wrong weight
    # or factor moves the MAP by millimetres at least: the ranges alone move it 0.3 m).
    node_tol, correction_tol = b.bounds(REL_TOL, ABS_TOL, solutions=1)
    np.testing.assert_allclose(b.positions(values, "lv"), lv, rtol=0.0, atol=node_tol)
    np.testing.assert_allclose(b.positions(values, "fv"), fv, rtol=0.0, atol=node_tol)
    # No factor moves a heading here (module comment): the gradient in every heading is zero
    # whatever the positions, so they stay at their DR values up to the solve's rounding, eps
    # times the condition (node sigma over the 1 mm odometry floor) on values near 1 rad, for
    # each of the 24 unknowns (measured 3e-15 rad).
    heading_tol = float_tolerance(1.0, 3 * values.size(), b.node_sigma() / ODOMETRY_FLOOR_M)
    for name in ("lv", "fv"):
        for key in b.core.chains[name].keys:
            assert values.atPose2(key).theta() == pytest.approx(PARK_HEADINGS[name], abs=heading_tol)
    c = parked_correction(lv, fv)
    np.testing.assert_allclose(b.pair.estimate().offset, c, rtol=0.0, atol=correction_tol)
    # Not trivially the DR: the ranges (mean 100.3 m against 100 m of DR) pushed the two apart.
    assert float(np.linalg.norm(c)) > 0.3


@pytest.mark.parametrize("name", ["huber", "cauchy", "tukey"])
def test_the_graph_minimum_is_the_hand_robust_least_squares(name: Kernel) -> None:
    lv, fv = parked_map(name)
    b = build(parked_stream(), config("batch", name, prior=PARK_PRIOR))
    exact = tight_lm(b)
    # tight_lm's rule, floored by the cost's rounding (21 factors): J 4.8-6.3, node sigma 2.8 m
    # give 1.2-1.4 um (measured 7e-9 to 3.9e-8 m; a wrong kernel weight moves nodes 0.5-1.5 m).
    node_tol, _ = b.bounds(EXACT_TOL, EXACT_TOL, solutions=1)
    np.testing.assert_allclose(b.positions(exact, "lv"), lv, rtol=0.0, atol=node_tol)
    np.testing.assert_allclose(b.positions(exact, "fv"), fv, rtol=0.0, atol=node_tol)
    # The batch solution is polished (tight LM, then Gauss-Newton) before it is reported: polish's
    # rule on J 4.8-6.3 and the correction's 18.5 m sigma leaves 60-70 um (the old estimator's
    # default-tolerance LM left Huber 3.9 mm, Cauchy 2.2 mm, Tukey 0.34 mm, which this now catches).
    got = b.pair.estimate().offset
    _, correction_tol = b.bounds(REL_TOL, ABS_TOL, solutions=1)
    assert float(np.linalg.norm(got - parked_correction(lv, fv))) <= correction_tol
    # The kernel matters here: the 97 m and 103 m ranges are 3 sigma off (measured 0.57-1.5 m).
    plain = parked_correction(*parked_map())
    assert float(np.linalg.norm(got - plain)) > 0.1


@pytest.mark.parametrize("mode", ["isam2", "fixed-lag"])
def test_incremental_modes_reach_the_hand_least_squares(mode: Mode) -> None:
    lv, fv = parked_map()
    b = build(parked_stream(), config(mode, "none", prior=PARK_PRIOR))
    values = b.core.solution()
    # Not finalized, so no stopping rule: all three updates are early ones, each followed by a
    # relinearisation of every variable, i.e. six Gauss-Newton steps from the DR. They converge
    # quadratically (error ~ e^2 / 97 m from 0.3 m: 1e-3, 1e-8, then rounding), so the estimate is
    # the hand one to rounding: eps on 100 m for each of 24 unknowns, times the condition (node
    # sigma over the 1 mm odometry floor), 1.5 nm (measured 2.6e-12 m; one step short is 1e-3 m).
    tol = float_tolerance(float(np.hypot(*PARK_FV)), 3 * values.size(), b.node_sigma() / ODOMETRY_FLOOR_M)
    np.testing.assert_allclose(b.positions(values, "lv"), lv, rtol=0.0, atol=tol)
    np.testing.assert_allclose(b.positions(values, "fv"), fv, rtol=0.0, atol=tol)
    np.testing.assert_allclose(b.pair.estimate().offset, parked_correction(lv, fv), rtol=0.0, atol=tol)


@pytest.mark.parametrize("mode", ["isam2", "fixed-lag"])
@pytest.mark.parametrize("name", ["huber", "cauchy", "tukey"])
def test_incremental_modes_reach_the_robust_map(mode: Mode, name: Kernel) -> None:
    """With a robust kernel, a finalized incremental estimate is its graph's MAP.

    Each range's kernel weight is refreshed only when iSAM2 relinearises; one step per range
    (onboard) leaves the estimate short of the MAP (before the fix: Huber 0.92 m, Cauchy 1.10 m,
    Tukey 3.74 m off on these three ranges). ``finalize()`` iterates to convergence.
    """
    lv, fv = parked_map(name)
    b = build(parked_stream(), config(mode, name, prior=PARK_PRIOR))
    b.finalize()
    got = b.pair.estimate().offset
    # finalize() ends in polish: its rule bounds the result as for the batch (node sigma 2.8 m,
    # correction 18.5 m: 10 um and 70 um), far below the 0.9-3.7 m of the unfixed estimate.
    node_tol, correction_tol = b.bounds(REL_TOL, ABS_TOL, solutions=1)
    assert float(np.linalg.norm(got - parked_correction(lv, fv))) <= correction_tol, (got, correction_tol)
    assert float(np.max(np.abs(b.positions(b.core.solution(), "lv") - lv))) <= node_tol


# --- 2. iSAM2 against batch on a noisy mission ----------------------------------------------------


@pytest.mark.parametrize("name", ["none", "huber", "cauchy"])
def test_isam2_final_estimate_is_the_batch_one(name: Kernel) -> None:
    """After ``finalize()`` iSAM2 sits at the same minimum as batch Levenberg-Marquardt."""
    msgs, _ = mission(Run(lv_bias_deg=2.0, fv_bias_deg=-3.0, noise_m=0.5, seed=1))
    batch = build(msgs, config("batch", name))
    # The batch's own graph: its odometry scales held, not unknowns (the incremental default).
    isam2 = build(msgs, replace(config("isam2", name), scale_unknown="off"))
    isam2.finalize()
    vb, vi = batch.core.solution(), isam2.core.solution()
    assert vb.size() == vi.size() == 2 * (90 + 1)
    keys = vb.keys()
    worst = max(float(np.linalg.norm(vb.atPose2(k).translation() - vi.atPose2(k).translation())) for k in keys)
    gap = float(np.linalg.norm(batch.pair.estimate().offset - isam2.pair.estimate().offset))
    # Both end in ``polish``, whose rule (REL_TOL on J ~ 50) leaves any linear function of the state
    # within sigma * sqrt(2 REL_TOL J) of the minimum (``tolerances.solver_tolerance``), two solutions
    # twice that. The sigmas are the graph's: a node's position up to 53 m (the common translation
    # the origin priors hold), the correction 6.3 m, so ~1.1 mm and ~0.13 mm. Measured: nodes 0.31 /
    # 0.05 / 0.19 um, correction 77 / 46 / 210 nm (none / huber / cauchy; an AMD CPU gave 1.6e-6 m
    # against the old, underived 1e-6 m bound). A lagging robust weight, the defect finalize() fixes,
    # still fails it: iSAM2 without finalize() is 30 mm (Huber) and 37 mm (Cauchy) off here.
    node_tol, correction_tol = batch.bounds(REL_TOL, ABS_TOL, solutions=2)
    assert worst <= node_tol, (worst, node_tol)
    assert gap <= correction_tol, (gap, correction_tol)
    # And the batch is the graph's minimum: a tight LM from it moves no node by more than polish's
    # rule allows (0.55 mm; measured 0.12 / 0.05 / 0.05 um; the old default-tolerance LM left up
    # to 2.5 mm with Cauchy, which this catches).
    exact = tight_lm(batch)
    node_tol, _ = batch.bounds(REL_TOL, ABS_TOL, solutions=1)
    assert max(float(np.linalg.norm(vb.atPose2(k).translation() - exact.atPose2(k).translation()))
               for k in keys) <= node_tol  # fmt: skip


# --- 3. fixed-lag memory -------------------------------------------------------------------------


def long_run(hours: int) -> list[Message]:
    # DR every 5 s is enough here (ranges fall on DR samples) and keeps a 3 h stream cheap.
    return mission(Run(duration_s=3600 * hours, nav_every_s=5))[0]


def test_fixed_lag_window_stays_bounded_while_isam2_grows() -> None:
    sizes = {}
    for hours in (1, 3):
        b = build(long_run(hours), config("fixed-lag", lag_s=300.0))
        assert b.pair.ranges_used == 360 * hours
        sizes[hours] = (b.core.solution().size(), b.core.factors().size())
        assert np.isfinite(b.pair.estimate().cov).all()
    # Nodes leave in batches (MARGINAL_BATCHES a lag), so the window holds up to 300 s * (1 + 1/4) of
    # ranges every 10 s: ~38 nodes a vehicle, plus the two origins kept in it, plus each vehicle's
    # odometry scale unknown (kept too). Measured 80.
    held_s = 300.0 * (1.0 + 1.0 / MARGINAL_BATCHES)
    assert sizes[1][0] <= 2 * (int(held_s) // 10 + 3) + 2
    assert abs(sizes[3][0] - sizes[1][0]) <= 2, sizes  # measured 66 and 66
    assert sizes[3][1] > 2.9 * sizes[1][1]  # the full record (factors()) still keeps everything
    grown = {}
    for hours in (1, 2):  # not 3: see test_long_missions_do_not_raise
        b = build(long_run(hours), config("isam2"))
        grown[hours] = b.core.solution().size()
    assert grown == {1: 2 * (360 + 1) + 2, 2: 2 * (720 + 1) + 2}  # nodes and the two scale unknowns


@pytest.mark.parametrize("mode", MODES)
def test_long_missions_do_not_raise(mode: Mode) -> None:
    """A 3 h mission (ranges every 10 s) runs in every mode.

    Was a bug (batch, isam2): at the 1006th range (t = 10060 s, the LV 15 km from its origin)
    iSAM2's Cholesky raised ``RuntimeError: Indeterminate linear system detected ... (l1005)``;
    the graph is not ill-posed (iSAM2 with QR factorization, now the default, runs the full 3 h).
    """
    est = solve(long_run(3), config(mode, lag_s=300.0))
    assert est.ranges_used == 1080
    assert np.isfinite(est.estimate().cov).all()


# --- 4. robust kernels against one gross range -----------------------------------------------------


@pytest.mark.parametrize("mode", ["batch", "isam2"])
def test_robust_kernels_shrug_off_one_gross_range(mode: Mode) -> None:
    run = Run(noise_m=0.5, seed=2)
    clean, _ = mission(run)
    spoiled, _ = mission(replace(run, outlier_at=850.0))  # 80 m too long, five ranges before the end
    shift = {}
    for name in KERNEL_K:
        a = solve(clean, config(mode, name)).estimate().offset
        b = solve(spoiled, config(mode, name)).estimate().offset
        shift[name] = float(np.linalg.norm(b - a))
    # Measured (batch / isam2): none 8.51 / 8.51 m, huber 0.056 / 0.047 m, cauchy 0.051 / 0.030 m,
    # tukey 0.057 / 0.055 m. (Tukey at Huber's 1.345 instead also drops every good range beyond
    # 1.345 sigma, and its answer jumped 0.24 m: hence the pinned 95 %-efficiency widths.)
    assert shift["none"] > 5.0, shift
    for name in ("huber", "cauchy", "tukey"):
        assert shift[name] < 0.15, shift


# --- 5. no ranges: the prior, never an exception ---------------------------------------------------


def dr_track(msgs: list[Message], vehicle: str) -> DrTrack:
    track = DrTrack(vehicle)
    for m in msgs:
        if isinstance(m, NavSample) and m.vehicle == vehicle:
            track.add(DrPose.of(m))
    return track


@pytest.mark.parametrize("mode", MODES)
def test_no_ranges_gives_zero_with_a_growing_covariance(mode: Mode) -> None:
    prior = DriftPrior(origin_sigma_m=1.5, offset_sigma_m=3.0)
    est = PairGraph(config(mode, prior=prior))
    # Per axis: the FV's origin (1.5^2) and the LV's, which adds the initial offset (1.5^2 + 3^2).
    assert est.estimate() == RelativeEstimate(0.0, 0.0, 0.0, (13.5, 0.0, 0.0, 13.5), status="prior")
    msgs, _ = mission(Run(duration_s=1200, ranges_until_s=0.0))
    assert not any(isinstance(m, RangeMeasurement) for m in msgs)
    for m in msgs:
        est.add(m)
    est.add(RangeMeasurement(5000.0, "fv", "lv", 150.0, 0.5))  # beyond the FV's DR: waits, unused
    assert est.ranges_used == 0
    assert est.keyframes == 0
    factors = est.factors()
    assert isinstance(factors, gtsam.NonlinearFactorGraph)
    assert factors.size() == 0
    per_m2 = math.radians(prior.compass_bias_sigma_deg) ** 2 + prior.scale_error_sigma**2
    tracks = (dr_track(msgs, "lv"), dr_track(msgs, "fv"))
    traces = []
    for t in (None, 600.0, 1200.0):
        out = est.estimate(t)
        assert out.t == (1200.0 if t is None else t)
        assert (out.offset_north, out.offset_east) == (0.0, 0.0)
        dist2 = 0.0
        for track in tracks:
            here, origin = track.at(out.t), track.origin
            dist2 += (here.north - origin.north) ** 2 + (here.east - origin.east) ** 2
        var = 2.0 * prior.origin_sigma_m**2 + prior.offset_sigma_m**2 + dist2 * per_m2
        assert out.covariance == pytest.approx((var, 0.0, 0.0, var), rel=1e-12)
        traces.append(float(np.trace(out.cov)))
    assert traces[1] < traces[2] == traces[0]
    # 1800 m of LV travel under a 3 deg compass prior: tens of metres, i.e. unobservable.
    assert math.sqrt(traces[0] / 2.0) > 1800.0 * math.radians(3.0)


# --- 6. the covariance: mapping Jacobian and marginals ------------------------------------------------


def _jacobian_run() -> list[Message]:
    # Ranges to 600 s, DR to 700 s: estimates at a node, between nodes, ahead of the last node on DR,
    # and beyond the DR (dead-reckoned): each has a different "ahead" lever for the heading.
    return mission(Run(duration_s=700, lv_bias_deg=2.0, fv_bias_deg=-3.0, noise_m=0.5, ranges_until_s=600.0))[0]


QUERY_TIMES: list[float | None] = [None, 595.0, 650.0, 760.0]


@pytest.fixture(scope="module", params=MODES)
def jacobian_graph(request: pytest.FixtureRequest) -> Built:
    mode: Mode = request.param
    return build(_jacobian_run(), config(mode))


def _numeric_jacobian(b: Built, t: float | None, monkeypatch: pytest.MonkeyPatch, step: float = 1e-5) -> FloatArray:
    """d correction / d (LV pose tangent, FV pose tangent) by central differences through the correction.

    The step balances rounding (positions of ~1 km: 1e-13 / step) against truncation (a 150 m
    heading lever: 150 step^2 / 6): both ~1e-8 here.
    """
    base = b.core.solution()
    keys = b.keys(t)
    jac = np.zeros((2, 6))
    with monkeypatch.context() as mp:
        mp.setattr(b.core.solver, "joint_covariance", lambda keys: np.eye(6))
        for col in range(6):
            key = keys[col // 3]
            shifted = []
            for sign in (1.0, -1.0):
                values = gtsam.Values(base)
                delta = np.zeros(3)
                delta[col % 3] = sign * step
                values.update(key, base.atPose2(key).retract(delta))
                shifted.append(b.correction(values, t).offset)
            jac[:, col] = (shifted[0] - shifted[1]) / (2.0 * step)
    return jac


@pytest.mark.parametrize("t", QUERY_TIMES)
def test_covariance_mapping_jacobian_is_the_derivative(
    jacobian_graph: Built, t: float | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    b = jacobian_graph
    jac = _numeric_jacobian(b, t, monkeypatch)
    # At a node the heading moves nothing; away from it the DR ahead of the node turns with it.
    assert (np.abs(jac[:, [2, 5]]).max() > 1.0) == (t is not None)
    a = np.random.default_rng(11).standard_normal((6, 6))
    sigma = a @ a.T + 0.1 * np.eye(6)
    with monkeypatch.context() as mp:
        mp.setattr(b.core.solver, "joint_covariance", lambda keys: sigma)
        reported = b.correction(b.core.solution(), t).cov
    np.testing.assert_allclose(reported, jac @ sigma @ jac.T, rtol=1e-6, atol=1e-9 * float(np.abs(reported).max()))


def _marginal_blocks(b: Built, keys: list[int]) -> FloatArray:
    """The 6x6 joint marginal of the two poses, assembled block by block by key (order-proof).

    Batch: from ``gtsam.Marginals`` on every factor at the solution, independent of the solver's
    own (METIS) elimination. Incremental: iSAM2's marginal is its Bayes tree's, linearised where
    each variable was last relinearised (up to the relinearise threshold from the estimate;
    ``Marginals`` at the estimate differs by ~1 % here), so it is the solver's own, checked for
    order against each pose's own marginal.
    """
    if b.core.config.solver.mode == "batch":
        joint = gtsam.Marginals(b.core.factors(), b.core.solution()).jointMarginalCovariance(gtsam.KeyVector(keys))
        return np.block([[joint.at(r, c) for c in keys] for r in keys])
    full = b.core.solver.joint_covariance(keys)
    # One Bayes tree marginalised two ways: each result within eps * cond of the largest entry, per
    # rounding on the 6-variable path (cond 1.5e9: 1.9e-6 of it; measured 2.6e-14 of each entry). A
    # block of the wrong pose differs by its whole size.
    tol = float_tolerance(float(np.abs(full).max()), full.shape[0], float(np.linalg.cond(full)))
    for i, key in enumerate(keys):
        block = full[3 * i : 3 * i + 3, 3 * i : 3 * i + 3]
        np.testing.assert_allclose(block, b.core.solver.joint_covariance([key]), rtol=0.0, atol=tol)
    return full


@pytest.mark.parametrize("t", QUERY_TIMES)
def test_reported_covariance_maps_the_pose_marginals(
    jacobian_graph: Built, t: float | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    b = jacobian_graph
    jac = _numeric_jacobian(b, t, monkeypatch)
    sigma = _marginal_blocks(b, b.keys(t))
    reported = b.pair.estimate(t).cov
    np.testing.assert_allclose(reported, jac @ sigma @ jac.T, rtol=1e-5, atol=1e-9 * float(np.abs(reported).max()))
    assert np.linalg.eigvalsh(reported).min() > 0.0


# --- 7. stream handling and settings -----------------------------------------------------------------


def test_ranges_wait_for_the_fv_dr() -> None:
    msgs, _ = mission(Run(duration_s=100))
    ranges = [m for m in msgs if isinstance(m, RangeMeasurement)]
    navs = [m for m in msgs if isinstance(m, NavSample)]
    b = build([*ranges, *navs], config())
    est = PairGraph()
    for r in ranges:
        est.add(r)
    assert est.ranges_used == 0
    for m in navs:
        est.add(m)
    assert est.ranges_used == len(ranges) == 10
    assert not est.unused
    assert est.keyframes == 2 * (len(ranges) + 1)
    assert b.core.chains["fv"].times == [0.0, *[r.t for r in ranges]]


def test_range_sigma_override_is_used() -> None:
    msgs, _ = mission(Run(duration_s=300))
    # A known start, so the ranges' noise (not the unknown initial offset) sets the covariance.
    known = DriftPrior(offset_sigma_m=1.0)
    told = solve(msgs, config(prior=known)).estimate().cov
    loose = solve(msgs, config(range_sigma_m=5.0, prior=known)).estimate().cov
    assert np.trace(loose) > 1.5 * np.trace(told)


# Each part validates itself (tests/coopnav/estimators/test_parts.py); these are GraphConfig's own.
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: GraphConfig(pair=Pair("lv", "lv")), "name two different vehicles"),
        (lambda: GraphConfig(beacons={"b1": (1.0,)}), "beacons"),
        (lambda: GraphConfig(beacons={"": (1.0, 2.0)}), "beacons"),
        (lambda: GraphConfig(beacons={"b1": (1.0, math.nan)}), "east"),
        (lambda: GraphConfig(beacon_sigma_m=0.0), "beacon_sigma_m"),
    ],
)
def test_config_validation(make: Callable[[], object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        make()

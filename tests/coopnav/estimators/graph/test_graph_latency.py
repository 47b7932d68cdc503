"""Tests for the onboard graph's bounded per-range work: leaf marginalisation and the spread re-check.

The fixed-lag solver keeps its window's oldest batch at the bottom of the Bayes tree and cuts it off
there (:class:`~coopnav.estimators.graph.fixed_lag.FixedLagSolver`); the branch re-check runs a piece
an update (:meth:`~coopnav.estimators.graph.branches.BranchGuard.check_steps`). Both must answer
as what they replace does.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gtsam
import numpy as np
import pytest
from test_branches import DURATION_S, SIGMA_M, stream
from tolerances import float_tolerance

from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph.fixed_lag import MARGINAL_BATCHES, FixedLagSolver
from coopnav.estimators.graph.solvers import make_solver
from coopnav.estimators.hypotheses import run_steps
from coopnav.estimators.parts import InitConfig, Mode, SolverConfig

LAG_S, STEP_S = 20.0, 1.0
#: Relinearise past this (m or rad): both solvers below share it.
THRESHOLD = 0.01


def _chain(n: int, seed: int) -> list[tuple[gtsam.NonlinearFactorGraph, gtsam.Values, int]]:
    """A noisy odometry chain with a position fix every 5 nodes: ``(factors, new value, key)`` per update."""
    rng = np.random.default_rng(seed)
    odometry = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.05, 0.05, 0.01]))
    fix = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.5, 0.5, 10.0]))
    truth, out = gtsam.Pose2(), []
    for i in range(n + 1):
        key = int(gtsam.symbol("x", i))
        factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        if i == 0:
            factors.add(gtsam.PriorFactorPose2(key, truth, gtsam.noiseModel.Isotropic.Sigma(3, 0.1)))
            values.insert(key, truth)
        else:
            step = gtsam.Pose2(1.0, 0.0, 0.05)
            truth = truth.compose(step)
            noisy = gtsam.Pose2(*(np.array([1.0, 0.0, 0.05]) + rng.normal(0.0, [0.05, 0.05, 0.01])))
            factors.add(gtsam.BetweenFactorPose2(int(gtsam.symbol("x", i - 1)), key, noisy, odometry))
            values.insert(key, truth.compose(gtsam.Pose2(*rng.normal(0.0, [0.3, 0.3, 0.02]))))
        if i % 5 == 0:
            factors.add(gtsam.PriorFactorPose2(key, gtsam.Pose2(truth.x(), truth.y(), 0.0), fix))
        out.append((factors, values, key))
    return out


def test_fixed_lag_estimates_as_gtsams_smoother_does() -> None:
    """The same window as GTSAM's ``IncrementalFixedLagSmoother`` with the same stamps, and the same estimates."""
    updates = _chain(int(6 * LAG_S / STEP_S), seed=3)
    ours = make_solver(SolverConfig(mode="fixed-lag", lag_s=LAG_S))
    assert isinstance(ours, FixedLagSolver)
    params = gtsam.ISAM2Params()
    params.relinearizeSkip = 1
    params.setRelinearizeThreshold(THRESHOLD)
    theirs = gtsam.IncrementalFixedLagSmoother(LAG_S, params)
    for i, (factors, values, key) in enumerate(updates):
        ours.add(factors, values, 0, stamps={key: i * STEP_S})
        theirs.update(factors, values, {key: ours._batch_stamp(i * STEP_S)})
    mine, gtsams = ours.solution(), theirs.calculateEstimate()
    assert sorted(mine.keys()) == sorted(gtsams.keys())
    assert mine.size() < len(updates) / 2  # the window, not the chain
    # Within what iSAM2's relinearisation threshold leaves between two orders of elimination.
    held = mine.keys()  # a KeyVector
    for key in held:
        a, b = mine.atPose2(key), gtsams.atPose2(key)
        assert math.hypot(a.x() - b.x(), a.y() - b.y()) < THRESHOLD
        assert abs(a.theta() - b.theta()) < THRESHOLD


class _GtsamSmoother(FixedLagSolver):
    """The fixed-lag solver as it was: GTSAM's smoother, its stamps batched alike (for comparison only)."""

    def _make(self, params: Any) -> Any:
        return gtsam.IncrementalFixedLagSmoother(self.config.lag_s, params)

    def _isam2(self) -> Any:
        return self._isam.getISAM2()

    def _update(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, **kw: Any) -> None:
        batch = self.config.lag_s / MARGINAL_BATCHES
        stamps = {k: math.ceil(t / batch) * batch for k, t in kw["stamps"].items()}
        now = max([*stamps.values(), getattr(self, "now", -math.inf)])
        self.now = now
        self._isam.update(factors, values, stamps | dict.fromkeys(kw["keep"], now))
        self.reeliminated += self._isam.getISAM2Result().getVariablesReeliminated()

    def _iterate(self) -> None:
        self._isam.update()


def test_fixed_lag_marginalises_without_re_eliminating_the_window() -> None:
    """On a pair graph (scale unknowns on every odometry factor, origins kept): less work than GTSAM's smoother."""
    solver_cfg = SolverConfig(mode="fixed-lag", lag_s=120.0, keep_history=False)
    runs = {}
    solvers: dict[str, FixedLagSolver] = {"ours": FixedLagSolver(solver_cfg), "gtsam": _GtsamSmoother(solver_cfg)}
    for name, solver in solvers.items():
        graph = PairGraph(GraphConfig(solver=solver_cfg, calibrate="off"), solver)
        for m in stream((25.0, 10.0)):
            graph.add(m)
        runs[name] = (solver.reeliminated, graph.estimate())
    (ours, mine), (theirs, gtsams) = runs["ours"], runs["gtsam"]
    assert ours < theirs, (ours, theirs)
    assert np.allclose(mine.offset, gtsams.offset, atol=THRESHOLD)


def test_fixed_lag_refuses_covariance_of_a_marginalised_node() -> None:
    updates = _chain(int(3 * LAG_S / STEP_S), seed=4)
    solver = make_solver(SolverConfig(mode="fixed-lag", lag_s=LAG_S))
    for i, (factors, values, key) in enumerate(updates):
        solver.add(factors, values, 0, stamps={key: i * STEP_S})
    first = updates[0][2]
    assert solver.marginalised(first) is not None
    with pytest.raises(Exception, match="left the fixed-lag window"):
        solver.joint_covariance([first])


@pytest.mark.parametrize("mode", ["isam2", "fixed-lag"])
@pytest.mark.parametrize("circling", [True, False])
def test_the_stepped_check_decides_as_the_whole_one(mode: Mode, circling: bool) -> None:
    """On the same state the stepped re-check finds what the whole one finds: fit, factor, alternatives.

    ``circling=False`` is the straight run whose mirror image and ring of placements fit as well.
    """
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode=mode), calibrate="off"))
    for m in stream((25.0, 10.0), circling=circling):
        graph.add(m)
    core, lv = graph.core, graph.config.pair.lv
    values = core.current_values()
    whole, stepped = dataclasses.replace(graph.branches), dataclasses.replace(graph.branches)
    better = whole.check(core, lv, values)
    move = run_steps(stepped.check_steps(core, lv, values))
    assert (better is None) == (move is None)
    assert stepped.fits == whole.fits
    assert stepped.variance_factor == whole.variance_factor
    assert len(stepped.alternatives) == len(whole.alternatives)
    # The weights come from whole-graph error differences, here from the moved part's: the
    # same up to the rounding of summing every factor's error.
    factors = core.comparable()
    bound = float_tolerance(float(factors.error(values)), factors.size()) / whole.variance_factor
    for a, b in zip(stepped.alternatives, whole.alternatives, strict=True):
        assert abs(a.weight - b.weight) <= bound
        assert a.move.equals(b.move, 1e-12)


@pytest.mark.parametrize("when", [1 / 6, 1 / 4, 1 / 3])
def test_a_wrong_branch_is_left_by_the_spread_recheck(when: float) -> None:
    """The mid-run wrong branch of the branches tests: left before the end, as the whole re-check leaves it.

    Forced soon after the settled start placed (placement_gate places at the 8th range; a
    sixth in is the 20th), its chain is bent onto the wrong side before the next check, so no rigid
    placement of it fits (variance factor 41-118) and the current state is no minimum of its
    window: such a state is rejected. (It was kept, since it "fitted" at that inflated factor:
    a quarter in ended "ambiguous", sigma 240-290 m over a 333 m error.)
    """
    offset = (40.0, 30.0)
    msgs = stream(offset, duration_s=2 * DURATION_S)
    half = int(len(msgs) * when)
    errors, switched = {}, {}
    for steps in (0, InitConfig().recheck_steps):
        graph = PairGraph(GraphConfig(solver=SolverConfig(mode="isam2"), init=InitConfig(recheck_steps=steps)))
        for m in msgs[:half]:
            graph.add(m)
        core = graph.core
        values = core.current_values()
        lv, fv = (values.atPose2(core.chains[v].keys[-1]) for v in ("lv", "fv"))
        core.reseed(core.turned(values, "lv", gtsam.Pose2(-2.0 * (lv.x() - fv.x()), -2.0 * (lv.y() - fv.y()), 0.0)))
        for m in msgs[half:]:
            graph.add(m)
        switched[steps] = graph.branches.switched  # before the end's own check
        errors[steps] = float(np.linalg.norm(graph.estimate().offset + np.array(offset)))
    assert switched[0] >= 1
    assert switched[InitConfig().recheck_steps] >= 1
    assert max(errors.values()) < SIGMA_M

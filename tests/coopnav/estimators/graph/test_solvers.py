"""Tests for coopnav.estimators.graph.solvers and .fixed_lag: the batch's checkpoints, "settled", the window."""

from __future__ import annotations

import gtsam
import numpy as np

from coopnav.estimators.graph.fixed_lag import MARGINAL_BATCHES, FixedLagSolver
from coopnav.estimators.graph.isam2 import EARLY
from coopnav.estimators.graph.solvers import BatchSolver, make_solver
from coopnav.estimators.parts import SolverConfig

NOISE = gtsam.noiseModel.Isotropic.Sigma(1, 1.0)


def _one_more(solver: BatchSolver, key: int) -> None:
    """A new scalar variable pulled to its key's value, counted as one range, started 5 off."""
    factors = gtsam.NonlinearFactorGraph()
    factors.add(gtsam.PriorFactorDouble(key, float(key), NOISE))
    values = gtsam.Values()
    values.insert(key, float(key) + 5.0)
    solver.add(factors, values, 1)


def test_the_batch_is_settled_exactly_at_its_checkpoints() -> None:
    solver = make_solver(SolverConfig(mode="batch"))
    assert isinstance(solver, BatchSolver)
    settled = []
    for key in range(1, 4 * EARLY + 1):
        _one_more(solver, key)
        settled.append(solver.settled)
        guess = solver.guess()
        # Settled: every variable at its solve; otherwise the newest is still at its start. The
        # priors are linear, so a solve is exact to rounding (eps on values up to 40: 1e-14) and
        # an unsolved variable is 5 off: any bound between tells the two apart.
        assert np.isclose(guess.atDouble(key), key, atol=1e-6) == solver.settled
    # Every early range, then each doubling (20, 40).
    assert [n for n, s in enumerate(settled, start=1) if s] == [*range(1, EARLY + 1), 2 * EARLY, 4 * EARLY]
    solver.reseed(solver.guess())
    assert not solver.settled  # a reseeded guess is a placement, not a solve


def test_incremental_solvers_are_always_settled() -> None:
    for mode in ("isam2", "fixed-lag"):
        assert make_solver(SolverConfig(mode=mode)).settled


def test_fixed_lag_marginalises_in_batches_and_keeps_at_least_the_lag() -> None:
    """Nodes leave the window a batch at a time: each stays ``lag`` to ``lag * (1 + 1/B)`` seconds."""
    lag, step = 20.0, 1.0
    solver = make_solver(SolverConfig(mode="fixed-lag", lag_s=lag))
    assert isinstance(solver, FixedLagSolver)
    origin = int(gtsam.symbol("x", 0))
    first = gtsam.NonlinearFactorGraph()
    first.add(gtsam.PriorFactorPose2(origin, gtsam.Pose2(), gtsam.noiseModel.Isotropic.Sigma(3, 1.0)))
    start = gtsam.Values()
    start.insert(origin, gtsam.Pose2())
    solver.add(first, start, 0, stamps={origin: 0.0})
    odometry = gtsam.noiseModel.Isotropic.Sigma(3, 0.1)
    oldest_age, drops = [], 0
    n = int(4 * lag / step)
    for i in range(1, n + 1):
        key, before = int(gtsam.symbol("x", i)), int(gtsam.symbol("x", i - 1))
        factors = gtsam.NonlinearFactorGraph()
        factors.add(gtsam.BetweenFactorPose2(before, key, gtsam.Pose2(1.0, 0.0, 0.0), odometry))
        values = gtsam.Values()
        values.insert(key, gtsam.Pose2(float(i), 0.0, 0.0))
        held_before = solver.solution().size()
        solver.add(factors, values, 1, stamps={key: i * step})
        held = solver.solution()
        drops += held.size() < held_before + 1
        oldest = min(j for j in range(i + 1) if held.exists(int(gtsam.symbol("x", j))))
        oldest_age.append((i - oldest) * step)
    # Never a node younger than the lag leaves; none older than a batch past it stays.
    assert min(oldest_age[int(lag / step) :]) >= lag
    assert max(oldest_age) <= lag * (1.0 + 1.0 / MARGINAL_BATCHES)
    # One marginalisation a batch (every lag / B seconds after the first lag), not one an update.
    assert drops == int((n * step - lag) / (lag / MARGINAL_BATCHES))

"""Tests for coopnav.estimators.graph.solvers: the batch's checkpoint schedule and what "settled" means."""

from __future__ import annotations

import gtsam
import numpy as np

from coopnav.estimators.graph.solvers import EARLY, BatchSolver, make_solver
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

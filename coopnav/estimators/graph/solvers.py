"""One solver per mode name, each exactly one algorithm, and :func:`make_solver` to pick one.

* :class:`BatchSolver` (``batch``, here): Levenberg-Marquardt over every factor. While
  the graph is built it re-solves after each of the first ranges (which move
  the solution far) and then whenever the ranges have doubled, so every new
  node starts from its predecessor's latest solution and a large drift does
  not send the final solve to a wrong minimum; the solves' total cost is at
  most about twice the final one's (a geometric series). An iSAM2 update per
  range instead cost 2.7 s of a 6 h log's 3.9 s (``coopnav bench speed``).
* :class:`~coopnav.estimators.graph.isam2.Isam2Solver` (``isam2``,
  :mod:`~coopnav.estimators.graph.isam2`): one iSAM2 update per batch of ranges.
* :class:`~coopnav.estimators.graph.fixed_lag.FixedLagSolver` (``fixed-lag``,
  :mod:`~coopnav.estimators.graph.fixed_lag`): iSAM2 in a window; older nodes are
  marginalised in batches as leaves of its Bayes tree, and the keys the graph
  names "kept" (origins, chain ends, beacons, range unknowns) are re-stamped to stay in it.

Every mode ends (:meth:`finalize`, or any solution the batch gives) with
:func:`~coopnav.estimators.graph.polish.polish`: tight Levenberg-Marquardt, then Gauss-Newton steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import gtsam
import numpy as np

from coopnav.estimators.graph.fixed_lag import FixedLagSolver
from coopnav.estimators.graph.isam2 import EARLY, Isam2Solver
from coopnav.estimators.graph.polish import Proxy, polish
from coopnav.estimators.graph.profile import Profile, UnknownRange
from coopnav.estimators.parts import SolverConfig
from coopnav.frames import FloatArray

#: Batch: after the early ranges, solve again whenever the ranges have grown by this factor.
_BATCH_GROWTH = 2.0


class BatchSolver:
    """``batch``: checkpointed Levenberg-Marquardt while building, polished when asked (module docstring)."""

    smoothed = True

    def __init__(self, config: SolverConfig) -> None:
        """Start empty (:attr:`settled`: whether the guess is the last add's solve, not DR-propagated).

        Args:
            config: The solver settings.
        """
        self.config = config
        self.graph = gtsam.NonlinearFactorGraph()
        self._guess = gtsam.Values()
        self._ranges = 0
        self._next_solve = 1
        self._solution: gtsam.Values | None = None
        self._marginals: Any = None
        self.settled = True
        self.profile = Profile()

    def add(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, ranges: int, **kw: Any) -> None:
        """Take new factors and the new variables' starting values, re-solving at the checkpoints.

        Args:
            factors: New factors.
            values: Starting values of the new variables.
            ranges: How many ranges the new factors hold.
            **kw: ``unknowns``: the new factors that are ranges with custom unknowns (a sequence
                of :class:`~coopnav.estimators.graph.profile.UnknownRange`, their index into
                ``factors``), solved folded (:mod:`coopnav.estimators.graph.profile`); others
                are the incremental solvers' and ignored.
        """
        unknowns: Sequence[UnknownRange] = kw.get("unknowns", ())
        self.profile.extend(unknowns, self.graph.size())
        self.graph.push_back(factors)
        self._guess.insert(values)
        self._solution = self._marginals = None
        self._ranges += ranges
        self.settled = self._ranges >= self._next_solve
        if not self.settled:
            return
        # GTSAM's default tolerances: these solves only place the next nodes' guesses.
        if self.profile.ranges:
            self._guess = self.profile.minimum(self.graph, self._guess, loose=True)
        else:
            self._guess = gtsam.LevenbergMarquardtOptimizer(self.graph, self._guess).optimize()
        n = self._ranges
        self._next_solve = n + 1 if n < EARLY else math.ceil(n * _BATCH_GROWTH)

    def current(self, key: int) -> Any:
        """A node's newest value (the starting guess of the next node along its chain)."""
        return self._guess.atPose2(key)

    def current_scalar(self, key: int) -> float:
        """A ``double`` variable's newest value."""
        return float(self._guess.atDouble(key))

    def guess(self) -> gtsam.Values:
        """Every variable's value as of the last checkpoint solve (no new solve)."""
        return self._solution if self._solution is not None else self._guess

    def retired_poses(self) -> dict[int, Any]:
        """Nodes that left the solver with their last estimate (none: the batch keeps every node)."""
        return {}

    def rebuild(self, graph: gtsam.NonlinearFactorGraph, unknowns: Sequence[UnknownRange]) -> None:
        """Take another graph of the same variables (re-noised) and its unknown ranges."""
        self.graph = graph
        self.profile = Profile(unknowns)
        self._solution = self._marginals = None

    def minimum(self, start: gtsam.Values) -> gtsam.Values:
        """The graph's minimum from a nearby start (the solution's solve, from elsewhere)."""
        return self.profile.minimum(self.graph, start) if self.profile.ranges else polish(self.graph, start)

    def reseed(self, values: gtsam.Values) -> None:
        """Start the next solve from ``values`` (every variable)."""
        self._guess = gtsam.Values(values)
        self._solution = self._marginals = None
        self.settled = False

    def marginalised(self, key: int) -> Any:
        """The last estimate of a node no longer in the solution (``None``: the batch keeps every node)."""
        del key

    def solution(self) -> gtsam.Values:
        """The minimum over every factor (cached while no factor is added)."""
        if self._solution is None:
            self._solution = self.minimum(self._guess) if self.graph.size() else gtsam.Values()
            self._guess = self._solution
            self.settled = True
        return self._solution

    def finalize(self, proxy: Proxy | None = None) -> None:
        """Solve now (every solution of the batch is already the polished minimum; no proxy)."""
        del proxy
        self.solution()

    def joint_covariance(self, keys: Sequence[int]) -> FloatArray:
        """The joint marginal covariance of some variables at the minimum.

        What ``gtsam.Marginals`` does, but eliminated in a METIS (nested dissection)
        order: the graph is a long ladder, and COLAMD's deep Bayes tree made each
        joint query walk most of it (24 h: 2.9 ms a query, 5x slower than this).
        Eliminated by QR on the whitened Jacobian, not Cholesky on its normal
        equations: those square the condition, and a loose gauge prior (its
        information ``1 / origin_sigma_m^2``) against millimetre odometry floors
        (``1e6``) then lost the gauge to rounding; ``prior.origin_sigma_m`` of 100 m
        made the system "indeterminate" on the thesis scenario, where QR solves to
        10 km (and at 1 m its covariance differs from Cholesky's by 1.5e-5: the
        rounding Cholesky already lost). The cost is the same (1,206 queries of a
        2 h log: 4.9 s against 5.3 s).
        """
        values = self.solution()
        if self._marginals is None:
            linear = self.graph.linearize(values)
            self._marginals = linear.eliminateMultifrontal(gtsam.Ordering.OrderingType.METIS, gtsam.EliminateQR)
        return np.asarray(self._marginals.jointMarginalCovariance(list(keys)).fullMatrix())

    def factors(self) -> gtsam.NonlinearFactorGraph:
        """Every factor."""
        return self.graph


Solver = BatchSolver | Isam2Solver | FixedLagSolver


def make_solver(config: SolverConfig) -> Solver:
    """The solver of a mode."""
    kinds: dict[str, type[Solver]] = {"batch": BatchSolver, "isam2": Isam2Solver, "fixed-lag": FixedLagSolver}
    return kinds[config.mode](config)

"""The ``isam2`` mode: one iSAM2 update per batch of ranges, polished at the end.

:class:`Isam2Solver` is also the base of the fixed-lag window
(:mod:`~coopnav.estimators.graph.fixed_lag`). Like every mode it ends
(:meth:`Isam2Solver.finalize`) with :func:`~coopnav.estimators.graph.polish.polish`:
tight Levenberg-Marquardt, then Gauss-Newton steps. :data:`EARLY` lives here, the
lowest module that uses it: the batch solver (:mod:`~coopnav.estimators.graph.solvers`)
imports it from here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gtsam
import numpy as np

from coopnav.estimators.graph.polish import Proxy, polish, tight_lm
from coopnav.estimators.graph.relinearize import Thresholds
from coopnav.estimators.parts import SolverConfig
from coopnav.frames import FloatArray

#: The first this many ranges (batch) or updates (incremental) move the solution far: the batch
#: solves after each, iSAM2 relinearises once more after each.
EARLY = 10
#: iSAM2 relinearises variables that moved more than this (m or rad) when the graph gives no
#: thresholds per variable type (:mod:`coopnav.estimators.graph.relinearize`, which the pose
#: graph derives from its first ranges): range factors are strongly nonlinear while the drift is
#: being found, and robust weights refresh only then.
RELINEARIZE_THRESHOLD = 0.01


class Isam2Solver:
    """``isam2``: one iSAM2 update per batch of ranges, after an optional Levenberg-Marquardt start."""

    smoothed = False
    #: Every update leaves the incremental estimate at its (lazily relinearised) solution.
    settled = True

    def __init__(self, config: SolverConfig) -> None:
        """Create the solver.

        Args:
            config: The solver settings.
        """
        self.config = config
        self._isam = self._make(self._params(None))
        self._updates = 0
        self._solution: gtsam.Values | None = None
        #: Variables relinearised, summed over the updates (what each update's cost grows with).
        self.relinearized = 0

    def _params(self, thresholds: Thresholds | None) -> Any:
        params = gtsam.ISAM2Params()
        params.relinearizeSkip = 1
        params.setRelinearizeThreshold(RELINEARIZE_THRESHOLD if thresholds is None else thresholds.threshold_map())
        params.setFactorization(self.config.factorization)
        return params

    def _make(self, params: Any) -> Any:
        return gtsam.ISAM2(params)

    def _isam2(self) -> Any:
        return self._isam

    def add(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, ranges: int, **kw: Any) -> None:
        """One incremental update (the first from a Levenberg-Marquardt solve if ``start_ranges``).

        ``kw["relinearize"]`` (:class:`~coopnav.estimators.graph.relinearize.Thresholds`), read at
        the first update only, sets the relinearisation thresholds per variable type: they derive
        from the first ranges' sigma, so the (still empty) smoother is made again with them there.
        """
        del ranges
        if self._updates == 0:
            thresholds: Thresholds | None = kw.get("relinearize")
            if thresholds is not None:
                self._isam = self._make(self._params(thresholds))
            if self.config.start_ranges:
                values = gtsam.LevenbergMarquardtOptimizer(factors, values, tight_lm()).optimize()
        self._update(factors, values, **kw)
        self._updates += 1
        # While the first ranges still move the solution far, one more relinearising step
        # lets iSAM2 follow toward the new minimum; later single updates suffice.
        if self._updates <= EARLY:
            self._iterate()
        self._solution = None

    def _update(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, **_: Any) -> None:
        self.relinearized += self._isam.update(factors, values).getVariablesRelinearized()

    def _iterate(self) -> None:
        self._isam.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), force_relinearize=True)

    def current(self, key: int) -> Any:
        """A node's current estimate."""
        return self._isam.calculateEstimatePose2(key)

    def current_scalar(self, key: int) -> float:
        """A ``double`` variable's current estimate (kept in the window: never marginalised)."""
        return float(self._isam.calculateEstimateDouble(key))

    def guess(self) -> gtsam.Values:
        """Every variable's current estimate."""
        return self.solution()

    def retired_poses(self) -> dict[int, Any]:
        """Nodes that left the solver with their last estimate (none: iSAM2 keeps every node)."""
        return {}

    def marginalised(self, key: int) -> Any:
        """The last estimate of a node no longer in the solution (``None``: iSAM2 keeps every node)."""
        del key

    def solution(self) -> gtsam.Values:
        """The current estimate (after :meth:`finalize`: the polished minimum of the solver's factors)."""
        if self._solution is None:
            self._solution = self._isam.calculateEstimate() if self._updates else gtsam.Values()
        return self._solution

    def finalize(self, proxy: Proxy | None = None) -> None:
        """Polish the incremental estimate to its graph's minimum (for the end of a log; :func:`polish`'s proxy).

        Onboard each update gets one incremental step, and iSAM2 relinearises only
        variables that moved past its threshold, so a robust kernel's weights can
        lag. :func:`polish` on the solver's own factors (for the fixed-lag smoother:
        its window with the marginal factors) finds the minimum batch mode returns.
        """
        if self._updates:
            self._solution = polish(self.factors(), self._isam.calculateEstimate(), proxy)

    def joint_covariance(self, keys: Sequence[int]) -> FloatArray:
        """The joint marginal covariance of some variables, from the Bayes tree."""
        return np.asarray(self._isam2().jointMarginalCovariance(gtsam.KeyVector(list(keys))).fullMatrix())

    def factors(self) -> gtsam.NonlinearFactorGraph:
        """The solver's own factors."""
        factors: gtsam.NonlinearFactorGraph = self._isam.getFactorsUnsafe()
        return factors

"""One solver per mode name, each exactly one algorithm.

* :class:`BatchSolver` (``batch``): Levenberg-Marquardt over every factor. While
  the graph is built it re-solves after each of the first ranges (which move
  the solution far) and then whenever the ranges have doubled, so every new
  node starts from its predecessor's latest solution and a large drift does
  not send the final solve to a wrong minimum; the solves' total cost is at
  most about twice the final one's (a geometric series). An iSAM2 update per
  range instead cost 2.7 s of a 6 h log's 3.9 s (``coopnav bench speed``).
* :class:`Isam2Solver` (``isam2``): one iSAM2 update per batch of ranges.
* :class:`FixedLagSolver` (``fixed-lag``): iSAM2 in a window; older nodes are
  marginalised in batches (:data:`MARGINAL_BATCHES`) as leaves of its Bayes tree,
  and the keys the graph names "kept" (origins, chain ends, beacons, range
  unknowns) are re-stamped to stay in it.

Every mode ends (:meth:`finalize`, or any solution the batch gives) with
:func:`polish`: tight Levenberg-Marquardt, then Gauss-Newton steps.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.polish import Proxy, polish, tight_lm
from coopnav.estimators.graph.profile import Profile, UnknownRange
from coopnav.estimators.graph.relinearize import Thresholds
from coopnav.estimators.parts import SolverConfig
from coopnav.frames import FloatArray

#: The first this many ranges (batch) or updates (incremental) move the solution far: the batch
#: solves after each, iSAM2 relinearises once more after each.
EARLY = 10
#: Batch: after the early ranges, solve again whenever the ranges have grown by this factor.
_BATCH_GROWTH = 2.0
#: iSAM2 relinearises variables that moved more than this (m or rad) when the graph gives no
#: thresholds per variable type (:mod:`coopnav.estimators.graph.relinearize`, which the pose
#: graph derives from its first ranges): range factors are strongly nonlinear while the drift is
#: being found, and robust weights refresh only then.
RELINEARIZE_THRESHOLD = 0.01
#: Fixed-lag: the window's nodes leave it in this many batches a lag, not at every update.
#: Each marginalisation re-eliminates the whole window (GTSAM's smoother orders the leaving
#: keys first), so marginalising at every update cost a window's elimination per range: on a
#: 15-minute log with a range a second and a 600 s window (1,200 nodes) 8x iSAM2's time.
#: Stamps are rounded up to a multiple of ``lag / MARGINAL_BATCHES``, so a node stays at least
#: ``lag`` and at most ``lag * (1 + 1 / MARGINAL_BATCHES)``: memory stays bounded, 25 % above
#: the window, and the elimination runs once every quarter window.
MARGINAL_BATCHES = 4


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


class FixedLagSolver(Isam2Solver):
    """``fixed-lag``: iSAM2 in a window of ``lag_s``; keeps the last estimate of what it marginalises.

    GTSAM's ``IncrementalFixedLagSmoother`` re-eliminated the whole window at every
    marginalisation: it marks every key below the leaving ones and orders all the
    window's keys again, and its ordering (COLAMD within "staying") then left the
    newest nodes deep in the tree, so the update after re-eliminated it all once more
    (``coopnav bench speed``, 1.5 h log: ~10 ms and ~7 ms against ~0.5 ms for an
    update that marginalises nothing). Here the window is a plain ``ISAM2`` and every
    update orders whatever it re-eliminates by the variables' stamp batches, oldest
    first, with the keys the graph keeps (origins, range unknowns, scales, chain
    ends) last, so along every path of the Bayes tree older batches lie below newer
    ones and the leaving batch is the tree's bottom: ``ISAM2.marginalizeLeaves``
    cuts it off and keeps its marginal on what it touched without re-eliminating the
    rest. (GTSAM checks that the keys are leaves only in debug builds, so the order
    must hold in every update, :meth:`_solve`.) Same window, same stamps, so the
    same estimates up to the relinearisation threshold (1.5 h log: the correction at
    every range within 1.2e-6 m of the smoother's).
    """

    def __init__(self, config: SolverConfig) -> None:
        """Create the solver.

        Args:
            config: The solver settings.
        """
        self._window: deque[tuple[float, int]] = deque()
        self._stamp_of: dict[int, float] = {}
        self._kept: set[int] = set()
        self._labels: dict[int, int] = {}  # each window key's elimination group, as ``_groups`` holds it
        self._groups = gtsam.KeyGroupMap()
        self._now = -math.inf
        self.retired: dict[int, Any] = {}
        #: Variables re-eliminated, summed over the updates (what a marginalisation must not make whole-window).
        self.reeliminated = 0
        super().__init__(config)

    def _update(
        self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, *,
        stamps: dict[int, float] | None = None, keep: Iterable[int] = (), **_: Any,
    ) -> None:  # fmt: skip
        # "now" is the newest stamp ever, not this update's: a range between existing nodes brings none.
        stamped = {key: self._batch_stamp(t) for key, t in (stamps or {}).items()}
        self._now = max(self._now, *stamped.values()) if stamped else self._now
        self._kept = set(keep)
        stamped |= dict.fromkeys(self._kept, self._now)
        for key, t in stamped.items():
            self._stamp_of[key] = t
            self._window.append((t, key))
        leaving = self._leaving(self._now - self.config.lag_s, values)
        if leaving and self._updates:
            # Only the leaving nodes' estimates, not the whole window's (one back-substitution either way).
            isam = self._isam
            self.retired.update((k, isam.calculateEstimatePose2(k)) for k in leaving if isam.valueExists(k))
        self._solve(factors, values)
        if leaving:
            self._isam.marginalizeLeaves(_key_list(leaving))
            for key in leaving:
                del self._stamp_of[key]

    def _solve(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> None:
        """One iSAM2 update, its re-eliminated keys grouped by their batch, the oldest first and the kept keys last.

        CCOLAMD takes a group label below the number of variables it orders, so the labels
        are the batches' ranks (a window holds at most ``MARGINAL_BATCHES + 2``), capped
        below the number of keys this update surely re-eliminates: the new factors' and
        the kept ones, which sit at the root and are handed over as extra keys to
        re-eliminate. Those extra keys are left out of :attr:`relinearized` (GTSAM counts
        every key it marks).
        """
        involved = {*values.keys(), *factors.keys()}
        extra = self._kept - involved
        params = gtsam.ISAM2UpdateParams()
        params.extraReelimKeys = _key_list(extra)
        batch = self.config.lag_s / MARGINAL_BATCHES
        oldest = min(self._stamp_of.values())
        ranks = {key: round((t - oldest) / batch) for key, t in self._stamp_of.items() if key not in self._kept}
        top = max(0, min(max(ranks.values(), default=0) + 1, len(involved | extra) - 1))
        labels = {key: min(rank, top) for key, rank in ranks.items()} | dict.fromkeys(self._kept, top)
        # Only the labels that changed go to GTSAM's map: a window's worth of inserts cost ~1 ms an update.
        for key in self._labels.keys() - labels.keys():
            self._groups.erase(key)
        for key, label in labels.items():
            if self._labels.get(key) != label:
                self._groups.erase(key)
                self._groups.insert2(key, label)
        self._labels = labels
        params.constrainedKeys = self._groups
        result = self._isam.update(factors, values, params)
        self.relinearized += result.getVariablesRelinearized() - len(extra)
        self.reeliminated += result.getVariablesReeliminated()

    def _batch_stamp(self, t: float) -> float:
        """A key's stamp: its time rounded up to the next batch boundary (:data:`MARGINAL_BATCHES`)."""
        batch = self.config.lag_s / MARGINAL_BATCHES
        return math.ceil(t / batch) * batch

    def _leaving(self, oldest: float, new: gtsam.Values) -> list[int]:
        """The keys whose newest stamp is older than ``oldest`` (none just handed over)."""
        leaving = []
        while self._window and self._window[0][0] < oldest:
            stamp, key = self._window.popleft()
            # Only a key's newest stamp counts: kept keys are re-stamped every update.
            if self._stamp_of.get(key) == stamp and not new.exists(key):
                leaving.append(key)
        return list(dict.fromkeys(leaving))  # a key re-stamped alike twice is in the window twice

    def _iterate(self) -> None:
        self._solve(gtsam.NonlinearFactorGraph(), gtsam.Values())

    def current(self, key: int) -> Any:
        """A node's current estimate, or its last one if marginalised."""
        if key in self.retired:
            return self.retired[key]
        return super().current(key)

    def marginalised(self, key: int) -> Any:
        """A marginalised node's last estimate (``None`` if it was never marginalised)."""
        return self.retired.get(key)

    def retired_poses(self) -> dict[int, Any]:
        """Every marginalised node's last estimate."""
        return dict(self.retired)

    def joint_covariance(self, keys: Sequence[int]) -> FloatArray:
        """As :class:`Isam2Solver`'s, refused for a variable that left the window."""
        solution = self.solution()
        gone = [k for k in keys if not solution.exists(k)]
        if gone:
            raise EstimatorError(f"{gtsam.DefaultKeyFormatter(gone[0])} left the fixed-lag window; use mode='batch'")
        return super().joint_covariance(keys)


def _key_list(keys: Iterable[int]) -> Any:
    out = gtsam.KeyList()
    for key in keys:
        out.push_back(key)
    return out


Solver = BatchSolver | Isam2Solver | FixedLagSolver


def make_solver(config: SolverConfig) -> Solver:
    """The solver of a mode."""
    kinds: dict[str, type[Solver]] = {"batch": BatchSolver, "isam2": Isam2Solver, "fixed-lag": FixedLagSolver}
    return kinds[config.mode](config)

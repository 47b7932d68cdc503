"""The ``fixed-lag`` mode: iSAM2 in a window of ``lag_s``, older nodes marginalised as leaves of its Bayes tree.

Nodes leave in batches (:data:`MARGINAL_BATCHES` a lag), and the keys the graph
names "kept" (origins, chain ends, beacons, range unknowns) are re-stamped at
every update to stay in the window (:class:`FixedLagSolver`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from typing import Any

import gtsam

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.isam2 import Isam2Solver
from coopnav.estimators.parts import SolverConfig
from coopnav.frames import FloatArray

#: Fixed-lag: the window's nodes leave it in this many batches a lag, not at every update.
#: Each marginalisation re-eliminates the whole window (GTSAM's smoother orders the leaving
#: keys first), so marginalising at every update cost a window's elimination per range: on a
#: 15-minute log with a range a second and a 600 s window (1,200 nodes) 8x iSAM2's time.
#: Stamps are rounded up to a multiple of ``lag / MARGINAL_BATCHES``, so a node stays at least
#: ``lag`` and at most ``lag * (1 + 1 / MARGINAL_BATCHES)``: memory stays bounded, 25 % above
#: the window, and the elimination runs once every quarter window.
MARGINAL_BATCHES = 4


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

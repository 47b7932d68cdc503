"""The two-vehicle relative estimator: a view of the pose-graph core with the pair's two chains.

The LV's track is its full DR if any arrives, else its status reports
(:class:`~coopnav.estimators.inputs.RelativeInputs`); a status-report track's
odometry gets ``odometry.report_sigma_m`` of extra noise. Every range between
the pair, once the FV's DR covers its time, makes a node on each chain and a
``RangeFactorPose2`` between them.

Its correction and covariance are :func:`~coopnav.estimators.graph.relative.relative_estimate`'s,
kept honest by :class:`~coopnav.estimators.graph.branches.BranchGuard`: the
first ranges are held back until a global search has placed the LV's track,
later searches can move the solution to a better branch, and an estimate
says when another branch remains plausible (``"ambiguous"``) or the ranges
do not fit (``"inconsistent"``).
"""

from __future__ import annotations

import dataclasses
import logging
from collections import Counter
from collections.abc import Callable, Iterable
from functools import partial
from typing import Any

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.branches import BranchGuard
from coopnav.estimators.graph.calibrate import Calibration, calibrate
from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.held import HeldPlacement
from coopnav.estimators.graph.indeterminate import indeterminate_is_estimator_error, is_indeterminate
from coopnav.estimators.graph.relative import relative_estimate_and_lv
from coopnav.estimators.graph.solvers import Solver
from coopnav.estimators.hypotheses import Steps, run_steps
from coopnav.estimators.inputs import RangeObs, RelativeInputs, prior_estimate
from coopnav.estimators.track import DrTrack
from coopnav.messages import Message, RelativeEstimate

_LOG = logging.getLogger(__name__)


class PairGraph:
    """The factor-graph relative estimator of one pair (see the module docstring).

    Attributes:
        config: Its settings.
        smoothed: Whether estimates are smoothed (batch mode).
        unused: Ranges refused by the graph, by reason.
        calibration: The noise models calibrated on the log (:meth:`calibrate`), if they were.
    """

    def __init__(self, config: GraphConfig | None = None, solver: Solver | None = None) -> None:
        """Create an empty graph.

        Args:
            config: Settings (defaults if not given).
            solver: The solver (default: the mode's; a benchmark passes an instrumented one).
        """
        self.config = config or GraphConfig()
        self._inputs = RelativeInputs(self.config.pair)
        self._core = PoseGraph(self.config, solver)
        self.smoothed = self._core.solver.smoothed
        self.unused: Counter[str] = Counter()
        self.branches = BranchGuard(self.config)
        self.calibration: Calibration | None = None
        self._pending: Steps[Any | None] | None = None  # a re-check under way (InitConfig.recheck_steps)
        self._holding: Steps[HeldPlacement] | None = None  # a search of the held ranges under way

    @property
    def core(self) -> PoseGraph:
        """The pose-graph core (node-level values, factors)."""
        return self._core

    @property
    def inputs(self) -> RelativeInputs:
        """The DR tracks and ranges received."""
        return self._inputs

    @property
    def ranges_used(self) -> int:
        """Ranges in the graph."""
        return self._core.ranges_used

    @property
    def keyframes(self) -> int:
        """Pose nodes in the graph, both chains'."""
        return sum(len(c.keys) for c in self._core.chains.values())

    @property
    def dr_samples(self) -> int:
        """DR samples held, both tracks' (what bounded history keeps small)."""
        return len(self._inputs.lv) + len(self._inputs.fv)

    @property
    def ignored(self) -> Counter[str]:
        """Messages not about the pair, by kind."""
        return self._inputs.ignored

    @indeterminate_is_estimator_error
    def add(self, msg: Message) -> bool:
        """Take one message; ranges join the graph once the FV's DR covers their time.

        Args:
            msg: Any record of the stream.

        Returns:
            Whether it is used.
        """
        used = self._inputs.add(msg)
        if not self._inputs.pending:
            return used  # the common case, a DR sample with no range waiting (a day's log holds ~170 000)
        ready = self._inputs.take_ready()
        for rng in ready:
            if not self._add_range(self._inputs.observation(rng)) and rng is msg:
                used = False  # refused at once: not used after all
        if ready:
            self._advance()
            if not self.config.solver.keep_history:
                self._core.forget(self._inputs.tracks)
                if self.config.solver.mode == "fixed-lag":
                    # Ranges from before two windows go with the nodes (PoseGraph.forget).
                    self._inputs.forget_ranges_before(ready[-1].t - 2.0 * self.config.solver.lag_s)
        return used

    def _advance(self) -> None:
        """Hand new ranges to the solver: after the delayed start, and re-check the branch when due."""
        guard = self.branches
        if not guard.placed:
            if not guard.ready(self._lv_origin):
                self._hold()  # held back until the global search can place the LV's track
                return
            self._holding = None
            guard.place(self._core, self.config.pair.lv, self._lv_origin())
            self._core.flush(force=True)
            return
        self._core.flush()
        if self._pending is not None:
            self._step_recheck()
        # The batch re-checks only where it has just solved: between its checkpoints the newest
        # nodes are dead reckoning from the last solve, which no window of ranges fits, and a
        # placement compared with them wins for the wrong reason (a Cauchy graph moved that way
        # stayed 20 m off).
        elif guard.due and self._core.solver.settled:
            if self.smoothed or not self.config.init.recheck_steps:
                self._recheck(resolve=False)
            else:
                self._start_recheck()

    def _hold(self) -> None:
        """Search the held ranges, spread over updates as a re-check is, for the estimate meanwhile (graph.held)."""
        guard, steps = self.branches, self.config.init.recheck_steps
        if len(guard.samples) < self.config.init.min_ranges:
            return
        origin = self._lv_origin()
        if guard.held is None or not steps:  # the first search (or every one, unstepped) runs whole
            guard.held = run_steps(guard.hold_steps(origin))
            return
        # A search under way finishes on the ranges it began with; the next one takes the new ones.
        self._holding = self._holding or guard.hold_steps(origin)
        found = guard.held
        try:
            for _ in range(steps):
                next(self._holding)
        except StopIteration as done:
            found, self._holding = done.value, None
        guard.grow_held(found, origin)

    def _lv_origin(self) -> tuple[float, float]:
        origin = self._core.chains[self.config.pair.lv].dr[0]
        return (origin.north, origin.east)

    def _recheck(self, *, resolve: bool) -> None:
        core = self._core
        current = core.current_values()
        if core.can_reseed and not self.smoothed and not self.branches.fit_now(current):
            # The incremental solution has fallen behind its own ranges (iSAM2 relinearises
            # lazily; a range ring's valley bends away from the tangent). Restart it from its
            # graph's minimum, and compare branches only there: against the lagging values any
            # placement won (a straight run moved to its mirror, 228 m off, DR 174 m).
            _LOG.info("the incremental solution no longer fits the newest ranges; restarting it from its minimum")
            current = core.minimum()
            core.reseed(current)
        better = self.branches.check(core, self.config.pair.lv, current, resolve=resolve)
        if better is not None:
            self._take_branch(lambda: better)

    def _start_recheck(self) -> None:
        """Begin a re-check spread over this and the next updates (:meth:`BranchGuard.check_steps`).

        It works on a snapshot: the solver's values now, with the last estimates of the
        newest window's nodes that already left a fixed-lag window.
        """
        core = self._core
        core.flush(force=True)
        view = self._snapshot()
        if core.can_reseed and not self.branches.fit_now(view):
            _LOG.info("the incremental solution no longer fits the newest ranges; restarting it from its minimum")
            core.reseed(core.minimum())
            view = self._snapshot()
        self._pending = self.branches.check_steps(core, self.config.pair.lv, view)
        self._step_recheck()

    def _snapshot(self) -> gtsam.Values:
        core = self._core
        view = gtsam.Values(core.solver.solution())
        for s in self.branches.samples[-self.config.init.window_ranges :]:
            for key in (s.lv_key, s.fv_key):
                last = None if view.exists(key) else core.solver.marginalised(key)
                if last is not None:
                    view.insert(key, last)
        return view

    def _step_recheck(self) -> None:
        """Run the re-check under way for ``init.recheck_steps`` more pieces; take its answer when it ends."""
        assert self._pending is not None
        for _ in range(self.config.init.recheck_steps):
            try:
                next(self._pending)
            except StopIteration as done:
                self._pending = None
                if done.value is not None:  # moved from the values now: the check's snapshot is some updates old
                    self._take_branch(partial(self._moved, done.value))
                return

    def _moved(self, move: Any) -> gtsam.Values:
        """The current values with the LV's chain moved rigidly by ``move``."""
        return self._core.turned(self._core.current_values(), self.config.pair.lv, move)

    def _take_branch(self, better: Callable[[], gtsam.Values]) -> None:
        """Move to a better branch (its values, made if needed), or flag the estimates if the graph cannot restart."""
        core = self._core
        if not core.can_reseed:
            _LOG.warning("a better branch fits the newest ranges, but this graph cannot restart on it "
                         "(fixed-lag, or keep_history=False); estimates are flagged inconsistent")  # fmt: skip
            self.branches.variance_factor = max(self.branches.variance_factor, 1e6)
            return
        _LOG.warning("the ranges fit another placement of the LV's track better; the solution moved to it")
        core.reseed(better())

    def _tracks(self) -> dict[str, DrTrack]:
        return {self.config.pair.lv: self._inputs.lv, self.config.pair.fv: self._inputs.fv}

    def _add_range(self, obs: RangeObs) -> bool:
        pair, core = self.config.pair, self._core
        tracks = self._tracks()
        for name, track in tracks.items():
            reason = core.refusal(name, track, obs.t)
            if reason is not None:
                self.unused[f"range {reason}"] += 1
                return False
        report = self._inputs.lv_source == "report"
        extra = self.config.odometry.report_sigma_m if report else 0.0
        # The LV's chain first, as the pair's keys have always been made.
        key_lv = core.node(pair.lv, tracks[pair.lv], obs.t, extra)
        key_fv = core.node(pair.fv, tracks[pair.fv], obs.t)
        factor = core.add_range((pair.lv, pair.fv), (key_lv, key_fv), obs.t, obs.horizontal_m, obs.sigma_m)
        self.branches.record(obs, key_lv, key_fv, factor)
        return True

    @indeterminate_is_estimator_error
    def finalize(self) -> None:
        """Bring the estimate to its graph's minimum (the end of a log), checking the branch once more.

        A log shorter than the delayed start is placed from the ranges it has (three or
        more); with fewer the graph starts from dead reckoning. A batch graph whose config
        says ``calibrate="auto"`` then calibrates its noise models on the log
        (:meth:`calibrate`), once: the calibrated config says ``"off"``. If the calibration
        fails (GTSAM finds a step's system indeterminate), a warning says so and the
        graph goes back to the stated noise and its solution under it.
        """
        self._finalize_once()
        if not (self.config.calibrate == "auto" and self.smoothed and self._core.ranges_used):
            return
        stated, solved = self.config, gtsam.Values(self._core.solution())
        try:
            self._calibrate_finalised()
        except RuntimeError as err:
            if not is_indeterminate(err):  # only a calibration step that went too far is recovered from
                raise
            _LOG.warning("calibration failed on this log (%s); the estimates use the stated noise",
                         str(err).strip().splitlines()[0])  # fmt: skip
            self.renoise(dataclasses.replace(stated, calibrate="off"))
            self._core.reseed(solved)
            self._finalize_once()

    def _finalize_once(self) -> None:
        self._pending = self._holding = None  # the end's own re-check below supersedes one under way
        if not self._core.chains:
            return
        guard = self.branches
        if not guard.placed and len(guard.samples) >= 3:
            guard.place(self._core, self.config.pair.lv, self._lv_origin())
        self._core.finalize()
        if guard.placed:
            before = self._core.reseeded
            self._recheck(resolve=True)
            if self._core.reseeded > before:
                self._core.finalize()

    def calibrate(self, **kw: Any) -> Calibration:
        """Batch: calibrate the noise models on the graph as built, re-noise it, and finalise it again.

        Args:
            **kw: :func:`~coopnav.estimators.graph.calibrate.calibrate`'s options.

        Returns:
            The calibration (also kept as :attr:`calibration`), with this graph as its ``graph``.

        Raises:
            EstimatorError: For an incremental graph or one without ranges.
        """
        self._finalize_once()
        return self._calibrate_finalised(**kw)

    def _calibrate_finalised(self, **kw: Any) -> Calibration:
        got = calibrate(self._core, **kw)
        self.renoise(got.config)
        self._finalize_once()
        self.calibration = dataclasses.replace(got, graph=self)
        return self.calibration

    def renoise(self, config: GraphConfig) -> None:
        """Batch: take another config's noise models and scales (a calibrated one) without re-reading the log.

        Every odometry and range factor is made again (:meth:`PoseGraph.renoise`) and the
        branch samples take the new range sigmas; the next solution starts from the
        current one. Call :meth:`finalize` to solve and check the branch again.
        """
        self.config = config
        self.branches.renoise(config)
        self._core.renoise(config)

    def factors(self) -> gtsam.NonlinearFactorGraph:
        """Every factor added so far (see :meth:`PoseGraph.factors`)."""
        return self._core.factors()

    @indeterminate_is_estimator_error
    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t`` (default: the newest node) with its covariance.

        With no range yet, the correction is zero and its covariance what the
        prior alone allows after the distance travelled: the graph says the
        relative position is (nearly) unobservable.

        Args:
            t: Time (s).

        Returns:
            The estimate.

        Raises:
            EstimatorError: For a time older than the fixed-lag window.
        """
        pair, core = self.config.pair, self._core
        chains = core.chains
        if pair.fv not in chains or not self.branches.placed:
            held = self.branches.held
            if held is None or pair.fv not in chains:
                return prior_estimate(self._inputs, self.config.prior, t)
            when = self._inputs.fv.last_t if t is None else t
            here = self._inputs.lv.at(when)
            return held.estimate(when, np.array([here.north, here.east]))
        values = core.solution()
        fv_chain = chains[pair.fv]
        i = fv_chain.index(fv_chain.times[-1] if t is None else t)
        when = fv_chain.times[i] if t is None else t
        keys = [chains[pair.lv].keys[i], fv_chain.keys[i]]
        forgotten = i == 0 and fv_chain.pruned and when > fv_chain.times[0]
        if forgotten or not all(values.exists(k) for k in keys):
            kept = [k for k in fv_chain.keys if values.exists(k)]
            oldest = fv_chain.times[fv_chain.keys.index(kept[1 if len(kept) > 1 else 0])]
            raise EstimatorError(
                f"t={when:.1f} s is older than the fixed-lag window (from t={oldest:.1f} s, lag "
                f"{self.config.solver.lag_s:g} s); ask within the window or use mode='batch'"
            )
        tracks = self._tracks()
        ends = ((pair.lv, tracks[pair.lv]), (pair.fv, tracks[pair.fv]))
        est, lv_position = relative_estimate_and_lv(core, values, ends, when)
        cov, status = self.branches.widen(est.cov, lv_position, when)
        if status == "ok":
            return est
        cov = (cov + cov.T) / 2.0
        flat = (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1]))
        return RelativeEstimate(est.t, est.offset_north, est.offset_east, flat, status=status)


def calibrate_log(records: Iterable[Message], config: GraphConfig, **kw: Any) -> Calibration:
    """Calibrate a two-vehicle batch graph on a whole log with options (:meth:`PairGraph.calibrate`).

    The pair graph is built and solved once with ``config`` (the delayed start's global
    search and the branch re-checks run there), calibrated in place, and finalised once
    more under the calibrated noise (its branch checked again). A log without a range
    gives an empty calibration of the config as it is.

    Args:
        records: The log's records, in time order.
        config: The starting config (``config.pair`` names the vehicles).
        **kw: :func:`~coopnav.estimators.graph.calibrate.calibrate`'s options.

    Returns:
        The calibration, with the calibrated pair graph as its ``graph``.
    """
    graph = PairGraph(dataclasses.replace(config, calibrate="off"))
    for msg in records:
        graph.add(msg)
    if not graph.ranges_used:  # nothing to calibrate (the caller reports the log's problem)
        graph.finalize()
        return Calibration(graph.config, {}, 0, True, 0, 0, 0.0, "exact", graph)
    return graph.calibrate(**kw)


def calibration_of(estimator: object) -> Calibration | None:
    """What an estimator calibrated on its log: a pair graph's :attr:`PairGraph.calibration`, else ``None``."""
    return estimator.calibration if isinstance(estimator, PairGraph) else None

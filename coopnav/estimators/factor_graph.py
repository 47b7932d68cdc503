"""The relative navigation error as a GTSAM factor graph of odometry and range factors.

Each vehicle has ``Pose2`` nodes (``x = north, y = east, theta = heading``: the
same handedness as NED) at its DR origin and at every range time. Consecutive
nodes are tied by ``BetweenFactorPose2`` from the DR increment in the body
frame: a constant compass bias leaves those increments exact and only turns the
whole track about its origin, so it becomes each origin's unknown heading (a
loose prior), and a slowly varying bias a small heading random walk on every
increment; noise along and across track grows with the distance. Each range
is a ``RangeFactorPose2`` between the two vehicles' nodes at its time, with an
optional robust kernel. The origins' position priors fix the gauge: ranges
alone see neither a common translation nor a common rotation.

The correction at time ``t`` is ``e_LV(t) - e_FV(t)`` with each vehicle's error
``e = estimated position - DR position``; after the last node the error is
carried forward with the estimated heading error.

Modes: ``batch`` (Levenberg-Marquardt over everything), ``isam2``
(incremental, onboard) and ``fixed-lag`` (incremental with bounded memory:
nodes older than the lag are marginalised out; with
``keep_history=False`` the estimator's own record is bounded too).

Batch mode never runs the incremental solver: an iSAM2 update at every range
cost 2.7 s of a 6 h log's 3.9 s (``coopnav bench speed``). It still starts
Levenberg-Marquardt near the minimum, so a large drift does not send it to a
wrong one: while the graph is built, a cheap Levenberg-Marquardt solve runs
after each of the first ranges (which move the solution far) and then
whenever the number of ranges has doubled, and every new node starts from its
predecessor's latest solution composed with the DR increment. The solves'
total cost is at most about twice the final one's (a geometric series).

Nodes are keyframes at the range times only, not at every DR sample: the DR
between two ranges becomes one ``BetweenFactorPose2`` (its noise from the
distance travelled), which ``coopnav bench speed`` measures to cost no
accuracy against a node at every sample.
"""

from __future__ import annotations

import bisect
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.graph_parts import (
    FactorGraphConfig,
    Mode,
    Robust,
    incremental_smoother,
    odometry_noise,
    polish,
    pose_of,
    range_noise,
)
from coopnav.estimators.inputs import RangeObs, RelativeInputs, prior_estimate
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import Message, RelativeEstimate

__all__ = ["FactorGraphConfig", "FactorGraphEstimator", "Mode", "Robust"]

_LOG = logging.getLogger(__name__)
#: Extra iSAM2 iterations after each of the first ranges, which move the solution far.
_EXTRA_ITERATIONS = 1
_WARMUP_RANGES = 10
#: Batch mode: after the warm-up ranges, solve again whenever the ranges have grown by this factor.
_BATCH_GROWTH = 2.0


@dataclass(slots=True)
class _Chain:
    """One vehicle's nodes: keys, times and the DR poses they were made from.

    ``made`` counts every node ever made; with bounded history the lists keep
    the origin (index 0) and the recent nodes only (:meth:`forget_before`).
    """

    letter: str
    keys: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    dr: list[DrPose] = field(default_factory=list)
    made: int = 0

    def new_key(self) -> int:
        key = int(gtsam.symbol(self.letter, self.made))
        self.made += 1
        return key

    @property
    def pruned(self) -> bool:
        """Whether nodes between the origin and the oldest kept one were forgotten."""
        return self.made > len(self.keys)

    def forget_before(self, t: float) -> None:
        """Drop the nodes (but the origin) older than ``t``."""
        n = bisect.bisect_left(self.times, t, lo=1)
        if n > 1:
            del self.keys[1:n], self.times[1:n], self.dr[1:n]


class FactorGraphEstimator:
    """The factor-graph relative estimator (see the module docstring).

    Attributes:
        config: Its settings.
        inputs: The message stream, sorted into tracks and ranges.
        ranges_used: Ranges added to the graph.
    """

    def __init__(self, config: FactorGraphConfig | None = None) -> None:
        """Create an empty graph.

        Args:
            config: Settings (defaults if not given).
        """
        self.config = config or FactorGraphConfig()
        self.smoothed = self.config.mode == "batch"
        self.inputs = RelativeInputs(self.config.pair)
        self.ranges_used = 0
        self._chains = {"lv": _Chain("l"), "fv": _Chain("f")}
        self._batch = self.config.mode == "batch"
        # Every factor: what batch mode solves, and a record (graph()) in the others if kept.
        self._graph = gtsam.NonlinearFactorGraph()
        self._guess = gtsam.Values()  # batch: every node's latest solution (newer nodes: composed DR)
        self._next_solve = 1  # batch: the range count at which to solve again
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps: dict[int, float] = {}
        self._estimate: gtsam.Values | None = None
        self._marginals: Any = None  # batch mode: kept while the solution stands
        self._dirty = False
        self._smoother: Any = None
        if self.config.mode in ("fixed-lag", "isam2"):
            # QR, not Cholesky: hours of nearly rigid odometry make the normal equations too
            # ill-conditioned for Cholesky ("indeterminate system" after ~1000 ranges).
            self._smoother = incremental_smoother(self.config.mode, "QR", self.config.lag_s)

    # --- input ------------------------------------------------------------------------------
    def add(self, msg: Message) -> bool:
        """Take one message; ranges join the graph once the FV's DR covers their time.

        Args:
            msg: Any record of the stream.

        Returns:
            Whether it is used (counted in ``inputs.ignored`` by kind if not).
        """
        used = self.inputs.add(msg)
        if not self.inputs.pending:
            return used  # the common case, a DR sample with no range waiting (a day's log holds ~170 000)
        ready = self.inputs.take_ready()
        for rng in ready:
            self._add_range(self.inputs.observation(rng))
        if ready:
            self._update()
        return used

    def _tracks(self) -> dict[str, DrTrack]:
        return {"lv": self.inputs.lv, "fv": self.inputs.fv}

    def _ensure_origins(self) -> None:
        if self._chains["fv"].keys:
            return
        prior = self.config.prior
        sigmas = np.array([prior.origin_sigma_m, prior.origin_sigma_m,
                           math.radians(prior.compass_bias_sigma_deg)])  # fmt: skip
        for name, track in self._tracks().items():
            origin = track.origin
            self._append_node(name, origin, pose_of(origin))
            key = self._chains[name].keys[-1]
            self._add_factor(gtsam.PriorFactorPose2(key, pose_of(origin), gtsam.noiseModel.Diagonal.Sigmas(sigmas)))

    def _append_node(self, name: str, dr: DrPose, guess: gtsam.Pose2) -> int:
        chain = self._chains[name]
        key = chain.new_key()
        chain.keys.append(key)
        chain.times.append(dr.t)
        chain.dr.append(dr)
        if self._batch:
            self._guess.insert(key, guess)
        else:
            self._new_values.insert(key, guess)
            self._new_stamps[key] = dr.t
        return key

    def _add_factor(self, factor: Any) -> None:
        if not self._batch:
            self._new_graph.add(factor)
        if self.config.keep_history:
            self._graph.add(factor)

    def _add_range(self, obs: RangeObs) -> None:
        self._ensure_origins()
        keys = {}
        for name, track in self._tracks().items():
            chain = self._chains[name]
            dr = obs.lv if name == "lv" else obs.fv
            prev_dr, prev_key = chain.dr[-1], chain.keys[-1]
            between = pose_of(prev_dr).between(pose_of(dr))
            # Start the new node from the current estimate of the one before (not raw DR),
            # so the linearisation point stays near the solution as the drift grows.
            if self._batch:
                base = self._guess.atPose2(prev_key)
            elif self._new_values.exists(prev_key):
                base = self._new_values.atPose2(prev_key)
            else:
                base = self._smoother.calculateEstimatePose2(prev_key)
            key = self._append_node(name, dr, base.compose(between))
            extra = self.config.report_sigma_m if name == "lv" and self.inputs.lv_source == "report" else 0.0
            noise = odometry_noise(self.config, track, prev_dr.t, dr.t, extra)
            self._add_factor(gtsam.BetweenFactorPose2(prev_key, key, between, noise))
            keys[name] = key
        sigma = self.config.range_sigma_m or obs.sigma_m
        noise = range_noise(sigma, self.config.robust, self.config.robust_k)
        self._add_factor(gtsam.RangeFactorPose2(keys["lv"], keys["fv"], obs.horizontal_m, noise))
        self.ranges_used += 1

    def _update(self) -> None:
        if self._batch:
            self._update_batch()
            return
        if self._new_graph.size() == 0:
            return
        if self.config.mode == "fixed-lag":
            # The origins carry each vehicle's heading bias, which every new range informs:
            # keep them in the window (re-stamped now) and marginalise only the poses between.
            now = max(self._new_stamps.values(), default=0.0)
            stamps = self._new_stamps | {c.keys[0]: now for c in self._chains.values() if c.keys}
            self._smoother.update(self._new_graph, self._new_values, stamps)
        else:
            self._smoother.update(self._new_graph, self._new_values)
        # While the first ranges are still moving the solution far, a few empty updates
        # let iSAM2 relinearise toward the new minimum; later single updates suffice.
        if self.ranges_used <= _WARMUP_RANGES:
            for _ in range(_EXTRA_ITERATIONS):
                self._iterate()
        self._estimate = None  # computed when asked for
        self._marginals = None
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps = {}
        self._dirty = True
        if self.config.mode == "fixed-lag" and not self.config.keep_history:
            self._forget()

    def _forget(self) -> None:
        """Bounded history: drop what nothing older than the window can use any more.

        DR samples before the window, and ranges and nodes from before two
        windows (the nodes between one and two windows back are kept, so asking
        for those times still says "older than the window" rather than
        answering from the origin).
        """
        cutoff = self._chains["fv"].times[-1] - self.config.lag_s
        for track in self._tracks().values():
            track.forget_before(cutoff)
        for chain in self._chains.values():
            chain.forget_before(cutoff - self.config.lag_s)
        inputs = self.inputs
        inputs.ranges = [r for r in inputs.ranges if r.t >= cutoff - self.config.lag_s]
        inputs.processed = [r for r in inputs.processed if r.t >= cutoff - self.config.lag_s]

    def _update_batch(self) -> None:
        """Re-solve the graph at the checkpoints that keep the next nodes' starting guesses good."""
        self._estimate = None
        self._marginals = None
        self._dirty = True
        if self.ranges_used < self._next_solve:
            return
        # GTSAM's default tolerances: these solves only place the next nodes' guesses.
        self._guess = gtsam.LevenbergMarquardtOptimizer(
            self._graph, self._guess, gtsam.LevenbergMarquardtParams()
        ).optimize()
        n = self.ranges_used
        self._next_solve = n + 1 if n < _WARMUP_RANGES else math.ceil(n * _BATCH_GROWTH)

    def _iterate(self) -> None:
        """One more incremental step (iSAM2: relinearising whatever moved past its threshold)."""
        if self.config.mode == "fixed-lag":
            self._smoother.update()
        else:
            self._smoother.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), force_relinearize=True)

    def finalize(self) -> None:
        """Polish the incremental estimate to its graph's minimum (for the end of a log).

        Onboard each range gets one incremental step, and iSAM2 relinearises only
        variables that moved more than its threshold, so a robust kernel's weights
        can lag. At the end of a log, Levenberg-Marquardt on the solver's own
        factors (for the fixed-lag smoother: its window with the marginal factors)
        from the incremental estimate, polished by Gauss-Newton steps
        (:func:`~coopnav.estimators.graph_parts.polish`), finds the minimum that
        batch mode returns.
        """
        if not self._chains["fv"].keys or self.config.mode == "batch":
            return
        graph = self._smoother.getFactors() if self.config.mode == "fixed-lag" else self._smoother.getFactorsUnsafe()
        start = self._smoother.calculateEstimate()
        self._estimate = polish(graph, start)
        self._dirty = False

    # --- output ------------------------------------------------------------------------------
    def solution(self) -> gtsam.Values:
        """The current estimate of every node (batch mode: a tight Levenberg-Marquardt from the latest guesses)."""
        if not self._dirty and self._estimate is not None:
            return self._estimate
        if not self._chains["fv"].keys:
            return gtsam.Values()
        if self._batch:
            estimate = polish(self._graph, self._guess)
            self._guess = estimate
        else:
            estimate = self._smoother.calculateEstimate()
        self._estimate, self._dirty = estimate, False
        return self._estimate

    def graph(self) -> gtsam.NonlinearFactorGraph:
        """Every factor added so far (the fixed-lag smoother itself keeps only its window).

        Raises:
            EstimatorError: If the estimator was told not to keep its history.
        """
        if not self.config.keep_history:
            raise EstimatorError("graph(): this estimator keeps no record of its factors (keep_history=False)")
        return self._graph

    def _node_index(self, t: float) -> int:
        # bisect on the list itself: np.searchsorted would copy every node time into an array per call.
        return max(0, bisect.bisect_right(self._chains["fv"].times, t) - 1)

    def _joint_cov(self, keys: list[int], values: gtsam.Values) -> FloatArray:
        if self._batch:
            if self._marginals is None:
                # What gtsam.Marginals does, but eliminated in a METIS (nested dissection) order: the
                # graph is a long ladder, and COLAMD's deep Bayes tree made each joint marginal
                # query walk most of it (24 h: 2.9 ms a query, 5x slower than this).
                linear = self._graph.linearize(values)
                self._marginals = linear.eliminateMultifrontal(gtsam.Ordering.OrderingType.METIS)
            return np.asarray(self._marginals.jointMarginalCovariance(keys).fullMatrix())
        isam = self._smoother.getISAM2() if self.config.mode == "fixed-lag" else self._smoother
        return np.asarray(isam.jointMarginalCovariance(gtsam.KeyVector(keys)).fullMatrix())

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t`` (default: the newest node) with its covariance.

        With no range yet, the correction is zero and its covariance what the
        prior alone allows after the distance travelled: the graph says the
        relative position is (nearly) unobservable.

        Args:
            t: Time (s).

        Returns:
            The estimate.
        """
        if not self._chains["fv"].keys:
            return prior_estimate(self.inputs, self.config.prior, t)
        values = self.solution()
        i = self._node_index(self._chains["fv"].times[-1] if t is None else t)
        when = self._chains["fv"].times[i] if t is None else t
        keys = [self._chains["lv"].keys[i], self._chains["fv"].keys[i]]
        forgotten = i == 0 and self._chains["fv"].pruned and when > self._chains["fv"].times[0]
        if forgotten or not all(values.exists(k) for k in keys):
            kept = [c for c in self._chains["fv"].keys if values.exists(c)]
            oldest = self._chains["fv"].times[self._chains["fv"].keys.index(kept[1 if len(kept) > 1 else 0])]
            raise EstimatorError(
                f"t={when:.1f} s is older than the fixed-lag window (from t={oldest:.1f} s, lag "
                f"{self.config.lag_s:g} s); ask within the window or use mode='batch'"
            )
        # Scalar arithmetic, not 2x2 numpy products: a batch log asks this once per range (24 h: 5760 times).
        jac_rows: tuple[list[float], list[float]] = ([], [])
        c_north = c_east = 0.0
        tracks = self._tracks()
        for slot, (name, sign) in enumerate((("lv", 1.0), ("fv", -1.0))):
            pose = values.atPose2(keys[slot])
            node_dr, now_dr = self._chains[name].dr[i], tracks[name].at(when)
            theta = pose.theta()
            # The DR ahead of the node, turned by the node's heading error (zero at the node itself).
            cd, sd = math.cos(theta - node_dr.heading), math.sin(theta - node_dr.heading)
            a_north, a_east = now_dr.north - node_dr.north, now_dr.east - node_dr.east
            r_north, r_east = cd * a_north - sd * a_east, sd * a_north + cd * a_east
            c_north += sign * (pose.x() - node_dr.north + r_north - a_north)
            c_east += sign * (pose.y() - node_dr.east + r_east - a_east)
            # Position perturbations live in the pose's body frame; the heading one turns the carried increment.
            ct, st = math.cos(theta), math.sin(theta)
            jac_rows[0].extend((sign * ct, -sign * st, -sign * r_east))
            jac_rows[1].extend((sign * st, sign * ct, sign * r_north))
        jac = np.array(jac_rows)
        cov = jac @ self._joint_cov(keys, values) @ jac.T
        cov = (cov + cov.T) / 2.0
        flat = (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1]))
        return RelativeEstimate(float(when), c_north, c_east, flat)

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

Modes: ``batch`` (Levenberg-Marquardt over everything, started from the
incremental solution so a large drift does not send it to a wrong minimum),
``isam2`` (incremental, onboard) and ``fixed-lag`` (incremental with bounded
memory: nodes older than the lag are marginalised out).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.base import RangeObs, RelativeInputs, prior_estimate
from coopnav.estimators.graph_parts import (
    FactorGraphConfig,
    Mode,
    Robust,
    odometry_noise,
    pose_of,
    range_noise,
    tight_lm,
)
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import Message, RelativeEstimate

__all__ = ["FactorGraphConfig", "FactorGraphEstimator", "Mode", "Robust"]

_LOG = logging.getLogger(__name__)
#: Extra iSAM2 iterations after each of the first ranges, which move the solution far.
_EXTRA_ITERATIONS = 1
_WARMUP_RANGES = 10
#: iSAM2 relinearises variables that moved more than this (m or rad).
_RELINEARIZE_THRESHOLD = 0.01


@dataclass(slots=True)
class _Chain:
    """One vehicle's nodes: keys, times and the DR poses they were made from."""

    letter: str
    keys: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    dr: list[DrPose] = field(default_factory=list)

    def key(self, i: int) -> int:
        return int(gtsam.symbol(self.letter, i))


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
        self.inputs = RelativeInputs(self.config.pair)
        self.ranges_used = 0
        self._chains = {"lv": _Chain("l"), "fv": _Chain("f")}
        self._graph = gtsam.NonlinearFactorGraph()  # everything (batch solves and tests)
        self._initial = gtsam.Values()
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps: dict[int, float] = {}
        self._estimate: gtsam.Values | None = None
        self._marginals: Any = None  # batch mode: kept while the solution stands
        self._dirty = False
        params = gtsam.ISAM2Params()
        # Check for relinearisation every update, and relinearise any variable that moved
        # more than a centimetre / 10 mrad: range factors are strongly nonlinear while
        # the drift is being found, and robust weights are only refreshed on relinearising.
        params.relinearizeSkip = 1
        params.setRelinearizeThreshold(_RELINEARIZE_THRESHOLD)
        # QR, not Cholesky: hours of nearly rigid odometry make the normal equations too
        # ill-conditioned for Cholesky ("indeterminate system" after ~1000 ranges).
        params.setFactorization("QR")
        if self.config.mode == "fixed-lag":
            self._smoother: Any = gtsam.IncrementalFixedLagSmoother(self.config.lag_s, params)
        else:
            self._smoother = gtsam.ISAM2(params)

    # --- input ------------------------------------------------------------------------------
    def add(self, msg: Message) -> None:
        """Take one message; ranges join the graph once the FV's DR covers their time.

        Args:
            msg: Any record of the stream.
        """
        self.inputs.add(msg)
        ready = self.inputs.take_ready()
        for rng in ready:
            self._add_range(self.inputs.observation(rng))
        if ready:
            self._update()

    def _tracks(self) -> dict[str, DrTrack]:
        return {"lv": self.inputs.lv, "fv": self.inputs.fv}

    def _ensure_origins(self) -> None:
        if self._chains["fv"].keys:
            return
        prior = self.config.prior
        sigmas = np.array([prior.initial_offset_sigma_m, prior.initial_offset_sigma_m,
                           math.radians(prior.compass_bias_sigma_deg)])  # fmt: skip
        for name, track in self._tracks().items():
            origin = track.origin
            self._append_node(name, origin, pose_of(origin))
            key = self._chains[name].keys[-1]
            self._add_factor(gtsam.PriorFactorPose2(key, pose_of(origin), gtsam.noiseModel.Diagonal.Sigmas(sigmas)))

    def _append_node(self, name: str, dr: DrPose, guess: gtsam.Pose2) -> int:
        chain = self._chains[name]
        key = chain.key(len(chain.keys))
        chain.keys.append(key)
        chain.times.append(dr.t)
        chain.dr.append(dr)
        self._new_values.insert(key, guess)
        self._initial.insert(key, guess)
        self._new_stamps[key] = dr.t
        return key

    def _add_factor(self, factor: Any) -> None:
        self._new_graph.add(factor)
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
            base = (
                self._new_values.atPose2(prev_key) if self._new_values.exists(prev_key)
                else self._smoother.calculateEstimatePose2(prev_key)
            )  # fmt: skip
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
        from the incremental estimate finds the minimum that batch mode returns.
        """
        if not self._chains["fv"].keys or self.config.mode == "batch":
            return
        graph = self._smoother.getFactors() if self.config.mode == "fixed-lag" else self._smoother.getFactorsUnsafe()
        start = self._smoother.calculateEstimate()
        self._estimate = gtsam.LevenbergMarquardtOptimizer(graph, start, tight_lm()).optimize()
        self._dirty = False

    # --- output ------------------------------------------------------------------------------
    def solution(self) -> gtsam.Values:
        """The current estimate of every node (batch mode: Levenberg-Marquardt from the incremental one)."""
        if not self._dirty and self._estimate is not None:
            return self._estimate
        if not self._chains["fv"].keys:
            return gtsam.Values()
        estimate = self._smoother.calculateEstimate()
        if self.config.mode == "batch":
            estimate = gtsam.LevenbergMarquardtOptimizer(self._graph, estimate, tight_lm()).optimize()
        self._estimate, self._dirty = estimate, False
        return self._estimate

    def graph(self) -> gtsam.NonlinearFactorGraph:
        """Every factor added so far (the fixed-lag smoother itself keeps only its window)."""
        return self._graph

    def _node_index(self, t: float) -> int:
        times = self._chains["fv"].times
        return max(0, int(np.searchsorted(times, t, side="right")) - 1)

    def _joint_cov(self, keys: list[int], values: gtsam.Values) -> FloatArray:
        kv = gtsam.KeyVector(keys)
        if self.config.mode == "batch":
            if self._marginals is None:
                self._marginals = gtsam.Marginals(self._graph, values)
            return np.asarray(self._marginals.jointMarginalCovariance(kv).fullMatrix())
        isam = self._smoother.getISAM2() if self.config.mode == "fixed-lag" else self._smoother
        return np.asarray(isam.jointMarginalCovariance(kv).fullMatrix())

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
        if not all(values.exists(k) for k in keys):
            kept = [c for c in self._chains["fv"].keys if values.exists(c)]
            oldest = self._chains["fv"].times[self._chains["fv"].keys.index(kept[1 if len(kept) > 1 else 0])]
            raise EstimatorError(
                f"t={when:.1f} s is older than the fixed-lag window (from t={oldest:.1f} s, lag "
                f"{self.config.lag_s:g} s); ask within the window or use mode='batch'"
            )
        jac = np.zeros((2, 6))
        c = np.zeros(2)
        for slot, (name, sign) in enumerate((("lv", 1.0), ("fv", -1.0))):
            chain, track = self._chains[name], self._tracks()[name]
            pose = values.atPose2(keys[slot])
            node_dr, now_dr = chain.dr[i], track.at(when)
            dtheta = pose.theta() - node_dr.heading
            ahead = np.array([now_dr.north - node_dr.north, now_dr.east - node_dr.east])
            rot = np.array([[math.cos(dtheta), -math.sin(dtheta)], [math.sin(dtheta), math.cos(dtheta)]])
            err = np.array([pose.x() - node_dr.north, pose.y() - node_dr.east]) + (rot - np.eye(2)) @ ahead
            c += sign * err
            # Position perturbations live in the pose's body frame; the heading one turns the carried increment.
            r_world = np.array([[math.cos(pose.theta()), -math.sin(pose.theta())],
                                [math.sin(pose.theta()), math.cos(pose.theta())]])  # fmt: skip
            jac[:, 3 * slot : 3 * slot + 2] = sign * r_world
            jac[:, 3 * slot + 2] = sign * (rot @ np.array([-ahead[1], ahead[0]]))
        cov = jac @ self._joint_cov(keys, values) @ jac.T
        cov = (cov + cov.T) / 2.0
        flat = (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1]))
        return RelativeEstimate(float(when), float(c[0]), float(c[1]), flat)

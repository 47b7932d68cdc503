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
from typing import Any, Literal

import gtsam
import numpy as np

from coopnav import validate
from coopnav.errors import ConfigError, EstimatorError
from coopnav.estimators.base import DriftPrior, Pair, RangeObs, RelativeInputs, prior_estimate
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import Message, RelativeEstimate

_LOG = logging.getLogger(__name__)

Mode = Literal["batch", "isam2", "fixed-lag"]
Robust = Literal["none", "huber", "cauchy", "tukey"]
_SECONDS_PER_HOUR = 3600.0
#: Odometry sigmas never go below a millimetre / a thousandth of a degree, so a
#: zero-length increment keeps a well-conditioned (not infinite) information.
_MIN_SIGMA_M = 1e-3
_MIN_SIGMA_RAD = math.radians(1e-3)
#: Extra iSAM2 iterations after each new range (Gauss-Newton steps on the affected cliques).
_EXTRA_ITERATIONS = 1
_WARMUP_RANGES = 10
_RELINEARIZE_THRESHOLD = 0.01
_LM_TOL = 1e-12
_LM_MAX_ITERATIONS = 100


@dataclass(frozen=True, slots=True)
class FactorGraphConfig:
    """Settings of the factor-graph estimator.

    Attributes:
        pair: The two vehicles.
        mode: ``"batch"``, ``"isam2"`` or ``"fixed-lag"``.
        prior: Prior knowledge of each vehicle's DR error (origin position and heading).
        along_sigma_frac: White DR error along track per metre travelled.
        cross_sigma_frac: White DR error across track per metre travelled.
        heading_walk_deg_per_sqrt_h: Random walk of the compass bias.
        robust: Robust kernel on the ranges (default chosen by benchmark).
        robust_k: Kernel width in range sigmas (Cauchy's 95 %-efficiency width).
        range_sigma_m: Range sigma (``None``: each range's own ``sigma_m``).
        lag_s: Window of the fixed-lag smoother.
    """

    pair: Pair = field(default_factory=Pair)
    mode: Mode = "batch"
    prior: DriftPrior = field(default_factory=DriftPrior)
    along_sigma_frac: float = 0.002
    cross_sigma_frac: float = 0.001
    heading_walk_deg_per_sqrt_h: float = 0.5
    # Chosen by `coopnav bench kernels` (benchmarks/results/kernels.md): Cauchy at its
    # 95 %-efficiency width kept the clean RMSE and the lowest RMSE with p = 0.4
    # spurious ranges; Tukey's hard rejection fell into wrong minima.
    robust: Robust = "cauchy"
    robust_k: float = 2.3849
    range_sigma_m: float | None = None
    lag_s: float = 600.0

    def __post_init__(self) -> None:
        if self.mode not in ("batch", "isam2", "fixed-lag"):
            raise ConfigError(f"mode={self.mode!r}: choose 'batch', 'isam2' or 'fixed-lag'")
        if self.robust not in ("none", "huber", "cauchy", "tukey"):
            raise ConfigError(f"robust={self.robust!r}: choose 'none', 'huber', 'cauchy' or 'tukey'")
        validate.positive("along_sigma_frac", self.along_sigma_frac)
        validate.positive("cross_sigma_frac", self.cross_sigma_frac)
        validate.non_negative("heading_walk_deg_per_sqrt_h", self.heading_walk_deg_per_sqrt_h, "deg/sqrt(h)")
        validate.positive("robust_k", self.robust_k)
        if self.range_sigma_m is not None:
            validate.positive("range_sigma_m", self.range_sigma_m, "m")
        validate.positive("lag_s", self.lag_s, "s")


def _tight_lm() -> Any:
    """Levenberg-Marquardt run to the minimum, not GTSAM's default 1e-5 relative cost change."""
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(_LM_TOL)
    params.setAbsoluteErrorTol(_LM_TOL)
    params.setMaxIterations(_LM_MAX_ITERATIONS)
    return params


def pose_of(p: DrPose) -> gtsam.Pose2:
    """A DR pose as a GTSAM ``Pose2`` (north, east, heading)."""
    return gtsam.Pose2(p.north, p.east, p.heading)


def range_noise(sigma: float, robust: Robust, k: float) -> Any:
    """The range factor's noise model, robust if asked.

    Args:
        sigma: One-sigma range noise (m).
        robust: The kernel.
        k: Its width in sigmas (the noise model is whitened first).

    Returns:
        A GTSAM noise model.
    """
    base = gtsam.noiseModel.Isotropic.Sigma(1, sigma)
    kernels: dict[str, Any] = {
        "huber": gtsam.noiseModel.mEstimator.Huber,
        "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
        "tukey": gtsam.noiseModel.mEstimator.Tukey,
    }
    if robust == "none":
        return base
    return gtsam.noiseModel.Robust.Create(kernels[robust].Create(k), base)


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

    def _odometry_noise(self, track: DrTrack, t0: float, t1: float) -> Any:
        cfg = self.config
        dist = track.distance_between(t0, t1)
        walk = math.radians(cfg.heading_walk_deg_per_sqrt_h) * math.sqrt(max(t1 - t0, 0.0) / _SECONDS_PER_HOUR)
        sigmas = np.array([
            max(_MIN_SIGMA_M, cfg.along_sigma_frac * dist),
            max(_MIN_SIGMA_M, cfg.cross_sigma_frac * dist),
            max(_MIN_SIGMA_RAD, walk),
        ])  # fmt: skip
        return gtsam.noiseModel.Diagonal.Sigmas(sigmas)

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
            noise = self._odometry_noise(track, prev_dr.t, dr.t)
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
        self._estimate = gtsam.LevenbergMarquardtOptimizer(graph, start, _tight_lm()).optimize()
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
            estimate = gtsam.LevenbergMarquardtOptimizer(self._graph, estimate, _tight_lm()).optimize()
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
            return np.asarray(gtsam.Marginals(self._graph, values).jointMarginalCovariance(kv).fullMatrix())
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

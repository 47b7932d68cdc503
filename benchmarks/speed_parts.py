"""The speed benchmark's measurements: batch runs timed by phase, per-update latencies, the keyframe check.

Split from :mod:`benchmarks.speed_bench`, which runs them (some in fresh
processes), checks the targets and writes the results.
"""

from __future__ import annotations

import math
import time
from typing import Any

import gtsam
import numpy as np

from benchmarks.speed_logs import LogSpec, SyntheticLog, generate
from coopnav.estimators.factor_graph import FactorGraphConfig, FactorGraphEstimator
from coopnav.estimators.graph_parts import odometry_noise, polish, pose_of, range_noise
from coopnav.estimators.protocol import Estimator
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.eval import ErrorStats, distances
from coopnav.frames import FloatArray
from coopnav.messages import RangeMeasurement
from coopnav.models import horizontal_range

#: The keyframing check's log length (h).
KEYFRAME_HOURS = 1.0
_MS_PER_S = 1000.0
_P50, _P99 = 50.0, 99.0
#: Keyframes may cost at most this much RMSE against a node at every DR sample.
TARGET_KEYFRAME_RMSE_RATIO = 1.05


def growth_exponent(poses: list[int] | FloatArray, wall_s: list[float] | FloatArray) -> float:
    """The log-log slope of wall time against poses (1: linear, 2: quadratic).

    Args:
        poses: Graph sizes.
        wall_s: Their wall times.

    Returns:
        The least-squares slope of ``log(wall_s)`` on ``log(poses)``.

    Raises:
        ValueError: With fewer than two sizes, or non-positive numbers.
    """
    x, y = np.asarray(poses, dtype=np.float64), np.asarray(wall_s, dtype=np.float64)
    if x.size < 2 or x.size != y.size or (x <= 0).any() or (y <= 0).any():
        raise ValueError(f"need two or more positive (poses, wall_s) pairs; got {x.tolist()}, {y.tolist()}")
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def percentiles_ms(samples_s: list[float]) -> dict[str, float]:
    """p50, p99 and max of latencies given in seconds, in milliseconds."""
    a = np.asarray(samples_s, dtype=np.float64) * _MS_PER_S
    return {"p50_ms": float(np.percentile(a, _P50)), "p99_ms": float(np.percentile(a, _P99)), "max_ms": float(a.max())}


# --- batch -----------------------------------------------------------------------------------------


class _TimedBatch(FactorGraphEstimator):
    """``fg-batch`` with a clock on the calls that run inside GTSAM (checkpoint solves, marginals)."""

    def __init__(self, config: FactorGraphConfig) -> None:
        super().__init__(config)
        self.gtsam_s = 0.0

    def _update_batch(self) -> None:
        started = time.perf_counter()
        super()._update_batch()
        self.gtsam_s += time.perf_counter() - started

    def _joint_cov(self, keys: list[int], values: gtsam.Values) -> FloatArray:
        started = time.perf_counter()
        out = super()._joint_cov(keys, values)
        self.gtsam_s += time.perf_counter() - started
        return out


def batch_run(log: SyntheticLog, config: FactorGraphConfig | None = None) -> dict[str, Any]:
    """Smooth one log with ``fg-batch``: build, solve, the correction with covariance at every range.

    Args:
        log: The mission.
        config: The estimator's settings (default: ``fg-batch``'s).

    Returns:
        ``poses``, ``wall_s``, ``build_s``, ``solve_s``, ``covariance_s``, ``gtsam_s``,
        ``python_s`` and ``rmse_m``.
    """
    # The log in memory first, as `coopnav smooth` has it: the timing is the estimator's, not the generator's.
    records = list(log.stream(truth=False))
    est = _TimedBatch(config or FactorGraphConfig(mode="batch"))
    started = time.perf_counter()
    for msg in records:
        est.add(msg)
    built = time.perf_counter()
    est.solution()
    solved = time.perf_counter()
    offsets = np.array([est.estimate(float(t)).offset for t in log.range_times])
    done = time.perf_counter()
    wall = done - started
    gtsam_s = est.gtsam_s + (solved - built)
    poses = sum(len(c.keys) for c in est._chains.values())
    return {
        "poses": poses, "wall_s": wall, "build_s": built - started, "solve_s": solved - built,
        "covariance_s": done - solved, "gtsam_s": gtsam_s, "python_s": wall - gtsam_s,
        "rmse_m": ErrorStats.of(distances(offsets, log.true_correction)).rmse,
    }  # fmt: skip


def range_latencies(log: SyntheticLog, est: Estimator) -> list[float]:
    """Wall time of each ``add`` of a range (where every estimator here does its update).

    Args:
        log: The mission.
        est: A fresh estimator.

    Returns:
        Seconds per range.
    """
    out = []
    for msg in log.stream(truth=False):
        if isinstance(msg, RangeMeasurement):
            started = time.perf_counter()
            est.add(msg)
            out.append(time.perf_counter() - started)
        else:
            est.add(msg)
    return out


# --- keyframing -----------------------------------------------------------------------------------


def full_rate_rmse(log: SyntheticLog, keyframed: FactorGraphEstimator) -> float:
    """The RMSE of the correction from a graph with a node at every DR sample.

    Built here with the estimator's own noise models (origin priors, DR increments
    between consecutive samples, the same range factors) and solved from the
    keyframed solution (nodes between keyframes composed from the keyframe
    before with the DR increments), then polished to its minimum.

    Args:
        log: The mission.
        keyframed: The solved ``fg-batch`` estimator on the same log (for its start).

    Returns:
        RMSE (m) at the range times.
    """
    cfg = keyframed.config
    prior = cfg.prior
    sigmas = [prior.origin_sigma_m, prior.origin_sigma_m, math.radians(prior.compass_bias_sigma_deg)]
    prior_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array(sigmas))
    solved = keyframed.solution()
    graph, start = gtsam.NonlinearFactorGraph(), gtsam.Values()
    keys: dict[str, list[int]] = {}
    drs: dict[str, list[DrPose]] = {}
    node_at = {float(t): i for i, t in enumerate(log.range_times.tolist())}
    for letter, v in (("l", log.lv), ("f", log.fv)):
        track = DrTrack(v.name)
        poses = [DrPose(float(t), float(ne[0]), float(ne[1]), float(h), float(s), v.depth_m)
                 for t, ne, h, s in zip(log.t, v.dr_ne, v.dr_heading, v.dr_speed, strict=True)]  # fmt: skip
        for p in poses:
            track.add(p)
        chain = keyframed._chains["lv" if letter == "l" else "fv"]
        ks = [int(gtsam.symbol(letter, i)) for i in range(len(poses))]
        graph.add(gtsam.PriorFactorPose2(ks[0], pose_of(poses[0]), prior_noise))
        guess = solved.atPose2(chain.keys[0])
        start.insert(ks[0], guess)
        for i in range(1, len(poses)):
            between = pose_of(poses[i - 1]).between(pose_of(poses[i]))
            graph.add(gtsam.BetweenFactorPose2(ks[i - 1], ks[i], between,
                                               odometry_noise(cfg, track, poses[i - 1].t, poses[i].t)))  # fmt: skip
            node = node_at.get(poses[i].t)
            guess = solved.atPose2(chain.keys[node + 1]) if node is not None else guess.compose(between)
            start.insert(ks[i], guess)
        keys[letter], drs[letter] = ks, poses
    sample = {float(t): i for i, t in enumerate(log.t.tolist())}
    noise = range_noise(log.spec.range_sigma_m, cfg.robust, cfg.robust_k)
    horizontal = horizontal_range(log.range_m, log.fv.depth_m - log.lv.depth_m).range_m
    for t, h in zip(log.range_times.tolist(), horizontal.tolist(), strict=True):
        i = sample[t]
        graph.add(gtsam.RangeFactorPose2(keys["l"][i], keys["f"][i], h, noise))
    values = polish(graph, start)
    errors = []
    for t in log.range_times.tolist():
        i = sample[t]
        e = {}
        for letter in ("l", "f"):
            pose, dr = values.atPose2(keys[letter][i]), drs[letter][i]
            e[letter] = np.array([pose.x() - dr.north, pose.y() - dr.east])
        errors.append(e["l"] - e["f"])
    return ErrorStats.of(distances(np.array(errors), log.true_correction)).rmse


def keyframing(hours: float = KEYFRAME_HOURS) -> dict[str, Any]:
    """Keyframed ``fg-batch`` against a node at every DR sample, on one log.

    Args:
        hours: Mission length.

    Returns:
        Both RMSEs, their ratio, node counts and the description.
    """
    log = generate(LogSpec(hours=hours))
    est = FactorGraphEstimator(FactorGraphConfig(mode="batch"))
    for msg in log.stream(truth=False):
        est.add(msg)
    offsets = np.array([est.estimate(float(t)).offset for t in log.range_times])
    key_rmse = ErrorStats.of(distances(offsets, log.true_correction)).rmse
    full = full_rate_rmse(log, est)
    return {
        "description": "nodes only at range times (every 15 s), not at every 1 Hz DR sample: the DR between "
                       "two ranges is one BetweenFactorPose2 whose noise grows with the distance travelled",
        "hours": hours, "keyframe_poses": 2 * (log.range_index.size + 1), "full_rate_poses": 2 * log.t.size,
        "keyframe_rmse_m": key_rmse, "full_rate_rmse_m": full, "rmse_ratio": key_rmse / full,
        "target_ratio": TARGET_KEYFRAME_RMSE_RATIO, "met": key_rmse <= TARGET_KEYFRAME_RMSE_RATIO * full,
    }  # fmt: skip


# --- the whole benchmark --------------------------------------------------------------------------

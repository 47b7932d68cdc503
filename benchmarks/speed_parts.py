"""The speed benchmark's measurements: batch runs timed by phase, per-update latencies, the keyframe check.

Split from :mod:`benchmarks.speed_bench`, which runs them (some in fresh
processes), checks the targets and writes the results.

Accuracy is scored twice. ``rmse_m`` is the correction's raw error. The LV's
origin is an unknown initial offset (``prior.offset_sigma_m``), so the pair's
common rotation about the FV's origin rests on the two compass priors alone, and
the raw correction sees that rotation times the range (0.37 deg on the 1 h log is
7.6 m). ``aligned_rmse_m`` leaves out what ranges cannot see, as the fleet's
aligned score does (:func:`coopnav.eval.score_aligned`): the correction after the
one SE(2) fit of both vehicles' smoothed positions at the range times onto their
truth. The keyframing check compares aligned errors.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from typing import Any

import gtsam
import numpy as np

from benchmarks.speed_logs import LogSpec, SyntheticLog, generate
from coopnav.align import fit_se2
from coopnav.estimators.graph import FleetGraph, GraphConfig, PairGraph
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.factors import odometry_noise, pose_of, range_noise
from coopnav.estimators.graph.polish import polish
from coopnav.estimators.graph.solvers import BatchSolver
from coopnav.estimators.parts import SolverConfig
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


class _TimedBatch(BatchSolver):
    """``fg-batch``'s solver with a clock on the calls that run inside GTSAM (checkpoint solves, marginals).

    ``checkpoint_s`` is the part of ``gtsam_s`` spent in the adds that solved (a checkpoint).
    """

    def __init__(self, config: SolverConfig) -> None:
        super().__init__(config)
        self.gtsam_s = 0.0
        self.checkpoint_s = 0.0

    def add(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values, ranges: int, **kw: Any) -> None:
        started = time.perf_counter()
        super().add(factors, values, ranges, **kw)
        spent = time.perf_counter() - started
        self.gtsam_s += spent
        if self.settled:  # this add ran a checkpoint solve
            self.checkpoint_s += spent

    def joint_covariance(self, keys: Sequence[int]) -> FloatArray:
        started = time.perf_counter()
        out = super().joint_covariance(keys)
        self.gtsam_s += time.perf_counter() - started
        return out


def aligned_rmse(log: SyntheticLog, lv_ne: FloatArray, fv_ne: FloatArray) -> float:
    """The correction's RMSE after the pair's one SE(2) alignment onto the truth (the gauge left out).

    The fit (:func:`coopnav.align.fit_se2`, as :func:`coopnav.eval.score_aligned`) is over
    both vehicles' smoothed positions at the range times at once, so it removes only what
    the pair shares; the aligned correction is ``(A(LV) - LV DR) - (A(FV) - FV DR)``.

    Args:
        log: The mission.
        lv_ne: ``(m, 2)`` the LV's smoothed positions at ``log.range_times``.
        fv_ne: ``(m, 2)`` the FV's.

    Returns:
        RMSE (m) at the range times.
    """
    i = log.range_index
    fit = fit_se2(np.vstack([lv_ne, fv_ne]), np.vstack([log.lv.true_ne[i], log.fv.true_ne[i]]))
    aligned = (fit.apply(lv_ne) - log.lv.dr_ne[i]) - (fit.apply(fv_ne) - log.fv.dr_ne[i])
    return ErrorStats.of(distances(aligned, log.true_correction)).rmse


def node_positions(core: PoseGraph, vehicle: str, times: FloatArray) -> FloatArray:
    """A vehicle's solved keyframe positions at ``times`` (each a range time, so each a node).

    Args:
        core: A finalised graph.
        vehicle: The vehicle.
        times: Its keyframes' times.

    Returns:
        ``(m, 2)`` (north, east).
    """
    values, chain = core.solution(), core.chains[vehicle]
    poses = [values.atPose2(chain.keys[chain.index(float(t))]) for t in times]
    return np.array([[p.x(), p.y()] for p in poses], dtype=np.float64).reshape(-1, 2)


def pair_rmse(log: SyntheticLog, est: PairGraph) -> tuple[float, float]:
    """A finalised pair graph's raw and aligned correction RMSE at the range times (:func:`aligned_rmse`)."""
    offsets = np.array([est.estimate(float(t)).offset for t in log.range_times])
    raw = ErrorStats.of(distances(offsets, log.true_correction)).rmse
    lv, fv = (node_positions(est.core, v, log.range_times) for v in (log.lv.name, log.fv.name))
    return raw, aligned_rmse(log, lv, fv)


def batch_run(log: SyntheticLog, config: GraphConfig | None = None) -> dict[str, Any]:
    """Smooth one log with ``fg-batch``: build, solve, the correction with covariance at every range.

    Args:
        log: The mission.
        config: The estimator's settings (default: ``fg-batch``'s, not calibrated).

    Returns:
        ``poses``, ``wall_s``, ``build_s``, ``solve_s``, ``covariance_s``, ``gtsam_s``
        (of it ``checkpoint_s``), ``python_s``, ``python_share`` (:func:`python_share`),
        ``rmse_m`` (raw) and ``aligned_rmse_m`` (the gauge left out).
    """
    # The log in memory first, as `coopnav smooth` has it: the timing is the estimator's, not the generator's.
    records = list(log.stream(truth=False))
    # The graph as given, as the plain GTSAM script solves it: no calibration passes.
    cfg = config or GraphConfig(calibrate="off")
    solver = _TimedBatch(cfg.solver)
    est = PairGraph(cfg, solver)
    started = time.perf_counter()
    for msg in records:
        est.add(msg)
    built = time.perf_counter()
    est.finalize()
    solved = time.perf_counter()
    offsets = np.array([est.estimate(float(t)).offset for t in log.range_times])
    done = time.perf_counter()
    wall = done - started
    gtsam_s = solver.gtsam_s + (solved - built)
    poses = est.keyframes
    lv, fv = (node_positions(est.core, v, log.range_times) for v in (log.lv.name, log.fv.name))
    out = {
        "poses": poses, "wall_s": wall, "build_s": built - started, "solve_s": solved - built,
        "covariance_s": done - solved, "gtsam_s": gtsam_s, "checkpoint_s": solver.checkpoint_s,
        "python_s": wall - gtsam_s, "rmse_m": ErrorStats.of(distances(offsets, log.true_correction)).rmse,
        "aligned_rmse_m": aligned_rmse(log, lv, fv),
    }  # fmt: skip
    return {**out, "python_share": python_share(out)}


def python_share(row: dict[str, Any]) -> float:
    """Python's share of the graph's time, with coopnav's checkpoint solves out of the whole.

    ``python_s / (wall_s - checkpoint_s)``. The checkpoint solves (while building, to place the
    next nodes' guesses) are GTSAM time the plain script does not spend; left in the whole, as
    ``python_s / wall_s`` had them, extra solving would lower the share with no Python saved
    (6 h log: 0.45 with them, 0.53 without). Python is then measured against the GTSAM
    work of the job itself: the final solve and the covariance at every range.

    Args:
        row: A :func:`batch_run` result (``wall_s``, ``python_s``, ``checkpoint_s``).

    Returns:
        The share (0 to 1).
    """
    return float(row["python_s"] / (row["wall_s"] - row["checkpoint_s"]))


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


def origin_prior_sigmas(core: PoseGraph, vehicle: str) -> FloatArray:
    """The ``(north, east, heading)`` sigmas of a vehicle's origin prior, as the graph made it.

    Read from the graph's own factor, so a graph built beside it takes the same gauge
    (the FV's origin pinned, the other's an unknown offset) without restating the rule.

    Raises:
        ValueError: If the vehicle's origin has no prior in the graph.
    """
    origin, factors = core.chains[vehicle].keys[0], core.factors()
    for i in range(factors.size()):
        f = factors.at(i)
        if isinstance(f, gtsam.PriorFactorPose2) and f.keys() == [origin]:
            return np.asarray(f.noiseModel().sigmas(), dtype=np.float64)
    raise ValueError(f"{vehicle!r}: its origin has no prior in the graph; build it with PoseGraph")


def full_rate_rmse(log: SyntheticLog, cfg: GraphConfig) -> tuple[float, float]:
    """The raw and aligned correction RMSE (:func:`aligned_rmse`) of a graph with a node at every DR sample.

    Built here with the estimator's own noise models (the keyframed graph's origin
    priors, DR increments between consecutive samples, the same range factors) and
    solved from the keyframed solution at every sample (the keyframed fleet graph's
    tracks: each keyframe composed with the DR increments after it), then polished to
    its minimum.

    Args:
        log: The mission.
        cfg: The keyframed graph's settings.

    Returns:
        ``(raw, aligned)`` RMSE (m) at the range times.
    """
    # The full-rate graph holds the odometry scales, as the uncalibrated pair batch does: so does its start.
    keyframed = FleetGraph(dataclasses.replace(cfg, scale_unknown="off"))
    for msg in log.stream(truth=False):
        keyframed.add(msg)
    keyframed.finalize()
    graph, start = gtsam.NonlinearFactorGraph(), gtsam.Values()
    keys: dict[str, list[int]] = {}
    drs: dict[str, list[DrPose]] = {}
    for letter, v in (("l", log.lv), ("f", log.fv)):
        track = DrTrack(v.name)
        poses = [DrPose(float(t), float(ne[0]), float(ne[1]), float(h), float(s), v.depth_m)
                 for t, ne, h, s in zip(log.t, v.dr_ne, v.dr_heading, v.dr_speed, strict=True)]  # fmt: skip
        for p in poses:
            track.add(p)
        ks = [int(gtsam.symbol(letter, i)) for i in range(len(poses))]
        prior_noise = gtsam.noiseModel.Diagonal.Sigmas(origin_prior_sigmas(keyframed.core, v.name))
        graph.add(gtsam.PriorFactorPose2(ks[0], pose_of(poses[0]), prior_noise))
        smoothed = keyframed.trajectory(v.name, log.t)
        for i, (n, e, h) in enumerate(zip(smoothed.north, smoothed.east, smoothed.heading, strict=True)):
            start.insert(ks[i], gtsam.Pose2(float(n), float(e), float(h)))
        for i in range(1, len(poses)):
            between = pose_of(poses[i - 1]).between(pose_of(poses[i]))
            noise = odometry_noise(cfg.odometry, track, poses[i - 1].t, poses[i].t)
            graph.add(gtsam.BetweenFactorPose2(ks[i - 1], ks[i], between, noise))
        keys[letter], drs[letter] = ks, poses
    noise = range_noise(log.spec.range_sigma_m, cfg.robust)
    horizontal = horizontal_range(log.range_m, log.fv.depth_m - log.lv.depth_m).range_m
    for i, h in zip(log.range_index.tolist(), horizontal.tolist(), strict=True):
        graph.add(gtsam.RangeFactorPose2(keys["l"][i], keys["f"][i], h, noise))
    values = polish(graph, start)
    at = {letter: np.array([[values.atPose2(k).x(), values.atPose2(k).y()] for k in (ks[i] for i in log.range_index)])
          for letter, ks in keys.items()}  # fmt: skip
    dr = {letter: np.array([[drs[letter][i].north, drs[letter][i].east] for i in log.range_index]) for letter in keys}
    raw = ErrorStats.of(distances((at["l"] - dr["l"]) - (at["f"] - dr["f"]), log.true_correction)).rmse
    return raw, aligned_rmse(log, at["l"], at["f"])


def keyframing(hours: float = KEYFRAME_HOURS) -> dict[str, Any]:
    """Keyframed ``fg-batch`` against a node at every DR sample, on one log.

    Args:
        hours: Mission length.

    Returns:
        Both RMSEs (raw and aligned), their aligned ratio, node counts and the description.
    """
    log = generate(LogSpec(hours=hours))
    cfg = GraphConfig(calibrate="off")
    est = PairGraph(cfg)
    for msg in log.stream(truth=False):
        est.add(msg)
    est.finalize()
    key_raw, key_aligned = pair_rmse(log, est)
    full_raw, full_aligned = full_rate_rmse(log, cfg)
    ratio = key_aligned / full_aligned
    return {
        "description": "nodes only at range times (every 15 s), not at every 1 Hz DR sample: the DR between "
                       "two ranges is one BetweenFactorPose2 whose noise grows with the distance travelled; "
                       "the ratio is of the aligned RMSEs (the pair's gauge left out)",
        "hours": hours, "keyframe_poses": 2 * (log.range_index.size + 1), "full_rate_poses": 2 * log.t.size,
        "keyframe_rmse_m": key_raw, "full_rate_rmse_m": full_raw,
        "keyframe_aligned_rmse_m": key_aligned, "full_rate_aligned_rmse_m": full_aligned, "rmse_ratio": ratio,
        "target_ratio": TARGET_KEYFRAME_RMSE_RATIO, "met": ratio <= TARGET_KEYFRAME_RMSE_RATIO,
    }  # fmt: skip


# --- the whole benchmark --------------------------------------------------------------------------

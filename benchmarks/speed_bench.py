"""``coopnav bench speed``: how fast, and in how much memory, the estimators run on long missions.

Writes ``speed.json`` and ``speed.md``. The logs are synthetic
(:mod:`benchmarks.speed_logs`): two vehicles, DR at 1 Hz, a range every 15 s,
missions of 1, 6, 24 and 72 h. Measured:

- ``batch``: the two-vehicle ``fg-batch`` (:class:`FactorGraphEstimator`, mode
  batch) on each length, each in a fresh child process (peak RSS is then the
  job's, not this process's): building the graph (every ``add``), the solve,
  and the smoothed correction with its covariance at every range, with the
  RMSE of that correction against the truth; the growth exponent is the
  log-log slope of wall time against poses.
- ``isam2`` and ``fixed_lag``: the latency of each ``add`` of a range (the
  incremental update happens there) over the 6 h mission; the fixed-lag
  smoother's peak memory at 6 h and 24 h in child processes that stream the log
  without keeping it, with ``keep_history=False`` (bounded) and with the default.
- ``ekf`` and ``closed_form``: the latency of each ``add`` of a range (6 h).
- ``python_overhead_fraction``: the share of the batch's time outside GTSAM's
  solvers (graph building in Python, DR bookkeeping, the covariance mapping),
  of the batch's time without its checkpoint solves
  (:func:`~benchmarks.speed_parts.python_share`: extra GTSAM work must not
  dilute it); the target ``python_share`` is it on the 24 h log.
- ``side_by_side`` (:mod:`benchmarks.speed_compare`): coopnav against a plain
  GTSAM script of the same graph on a 24 h two-vehicle bag and a 6 h
  5-vehicle bag (~590 000 messages), end to end, with reading and ``inspect``
  in messages/s, and the writing cost of each ``coopnav smooth`` output on a
  15-minute 10 Hz log.

The settings and targets are :mod:`benchmarks.speed_settings`, ``speed.md``
:mod:`benchmarks.speed_report`.

``coopnav bench speed --hours H`` scales every mission by ``H / 24`` (a quick
run while developing; the output-writing log stays 15 minutes).
- ``keyframing``: the graph's nodes are at range times only; on the 1 h log a
  graph with a node at every DR sample (same noise models) is solved too, and
  the RMSEs compared.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

from benchmarks.memory import peak_rss_mb, run_child
from benchmarks.options import BenchOptions
from benchmarks.speed_compare import (
    OUTPUTS_SPEC,
    compare_targets,
    measure_compare,
)
from benchmarks.speed_logs import LogSpec, generate, stream_messages
from benchmarks.speed_parts import (
    KEYFRAME_HOURS,
    TARGET_KEYFRAME_RMSE_RATIO,
    batch_run,
    growth_exponent,
    keyframing,
    percentiles_ms,
    python_share,
    range_latencies,
)
from benchmarks.speed_report import markdown
from benchmarks.speed_settings import (
    BATCH_HOURS,
    BATCH_KEYS,
    BEFORE_FIX,
    COMPARE_HOURS,
    FLAT_MEMORY_MB,
    LATENCY_HOURS,
    MEMORY_HOURS,
    PAIR,
    REFERENCE_HOURS,
    RESULT_JSON,
    RESULT_MD,
    TARGET_BATCH_24H_S,
    TARGET_FIXED_LAG_P99_MS,
    TARGET_PYTHON_SHARE,
    WALK_FACTOR,
)
from coopnav.estimators import registry
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.parts import OdometryNoise, SolverConfig
from coopnav.estimators.protocol import Estimator
from coopnav.io.publish import staged_files

# Settings: benchmarks.speed_settings'; the page: speed_report's. The tests take these from here, the children
# star-import their entry points.
__all__ = ["BATCH_HOURS", "BATCH_KEYS", "LATENCY_HOURS", "REFERENCE_HOURS", "batch_child",
           "fixed_lag_memory_child", "measure", "run", "scaled"]  # fmt: skip

_MS_PER_S = 1000.0
_KIB_PER_MIB = 1024.0
_PAGE_MB = os.sysconf("SC_PAGE_SIZE") / _KIB_PER_MIB**2


def _rss_mb() -> float:
    """This process's resident set size now (MiB)."""
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * _PAGE_MB


def batch_child(hours: float) -> None:
    """Child process entry: one batch run, printed as JSON with the peak RSS."""
    out = batch_run(generate(LogSpec(hours=hours)))
    print(json.dumps({"hours": hours, **out, "peak_mb": peak_rss_mb()}))


# --- fixed-lag memory -----------------------------------------------------------------------------


def fixed_lag_memory_child(hours: float, keep_history: bool) -> None:
    """Child process entry: stream a log through ``fg-fixed-lag`` as it is generated; print memory.

    Nothing but the estimator keeps the mission (the generator holds one hour at
    a time), so the peak RSS is the imports plus the estimator; ``estimator_mb``
    is the peak minus the RSS just before the estimator was made.
    """
    before = _rss_mb()
    est = PairGraph(GraphConfig(solver=SolverConfig(mode="fixed-lag", keep_history=keep_history)))
    for msg in stream_messages(LogSpec(hours=hours), truth=False):
        est.add(msg)
    est.estimate()
    peak = peak_rss_mb()
    print(json.dumps({"hours": hours, "keep_history": keep_history, "peak_mb": peak,
                      "estimator_mb": peak - before, "rss_end_mb": _rss_mb() - before}))  # fmt: skip


def _child(call: str) -> dict[str, Any]:
    return run_child(f"from benchmarks.speed_bench import *; {call}")


# --- per-update latency ---------------------------------------------------------------------------


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "machine": platform.machine(), "cpus": str(os.cpu_count())}
    for pkg in ("gtsam", "numpy", "filterpy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def measure(
    batch_hours: tuple[float, ...] = BATCH_HOURS,
    latency_hours: float = LATENCY_HOURS,
    memory_hours: tuple[float, ...] = MEMORY_HOURS,
    keyframe_hours: float = KEYFRAME_HOURS,
    compare_hours: tuple[float, float] = COMPARE_HOURS,
    outputs_spec: LogSpec = OUTPUTS_SPEC,
) -> dict[str, Any]:
    """Run every measurement.

    Args:
        batch_hours: Mission lengths of the batch runs (each in a child process).
        latency_hours: Mission length of the latency runs.
        memory_hours: Mission lengths of the fixed-lag memory runs (child processes).
        keyframe_hours: Mission length of the keyframing comparison.
        compare_hours: The side-by-side logs' lengths: two vehicles, the 5-vehicle fleet
            (:mod:`benchmarks.speed_compare`).
        outputs_spec: The output-writing log.

    Returns:
        ``speed.json``'s content.
    """
    started = time.perf_counter()
    load_start = os.getloadavg()
    batch = [_child(f"batch_child({h!r})") for h in batch_hours]
    log = generate(LogSpec(hours=latency_hours))
    bounded = GraphConfig(solver=SolverConfig(mode="fixed-lag", keep_history=False))
    makers: dict[str, Callable[[], Estimator]] = {
        "isam2": lambda: registry.make_estimator("fg-isam2", PAIR),
        "fixed_lag": lambda: registry.make_estimator("fg-fixed-lag", PAIR, bounded),
        "ekf": lambda: registry.make_estimator("ekf", PAIR),
        "closed_form": lambda: registry.make_estimator("closed-form", PAIR),
    }
    latency = {name: percentiles_ms(range_latencies(log, make())) for name, make in makers.items()}
    memory = {(h, keep): _child(f"fixed_lag_memory_child({h!r}, {keep!r})")
              for h in memory_hours for keep in (False, True)}  # fmt: skip
    key = keyframing(keyframe_hours)
    compare = measure_compare(*compare_hours, outputs_spec)
    # Why the RMSE grows with the mission: the same longest-but-one log with a 10x smaller heading walk.
    walk_hours = batch_hours[-2] if len(batch_hours) > 1 else batch_hours[-1]
    walk = OdometryNoise().heading_walk_deg_per_sqrt_h / WALK_FACTOR
    small_walk = batch_run(generate(LogSpec(hours=walk_hours)),
                           GraphConfig(odometry=OdometryNoise(heading_walk_deg_per_sqrt_h=walk),
                                       calibrate="off"))  # fmt: skip
    poses = [b["poses"] for b in batch]
    walls = [b["wall_s"] for b in batch]
    lo, hi = memory_hours[0], memory_hours[-1]
    bounded_growth = memory[(hi, False)]["estimator_mb"] - memory[(lo, False)]["estimator_mb"]
    fixed_lag = {
        **latency["fixed_lag"],
        "peak_mb_6h": memory[(lo, False)]["peak_mb"], "peak_mb_24h": memory[(hi, False)]["peak_mb"],
        "estimator_mb_6h": memory[(lo, False)]["estimator_mb"], "estimator_mb_24h": memory[(hi, False)]["estimator_mb"],
        "memory_flat": bounded_growth < FLAT_MEMORY_MB,
        "keep_history_default": {f"estimator_mb_{h:g}h": memory[(h, True)]["estimator_mb"] for h in memory_hours},
        "memory_hours": [lo, hi],
        "lag_s": SolverConfig().lag_s,
        "config": "mode='fixed-lag', keep_history=False",
    }  # fmt: skip
    by_hours = {b["hours"]: b for b in batch}
    batch_24 = by_hours.get(24.0, batch[-1])
    # The overhead at the length the batch target is set for (every length's is in "python_share_by_hours").
    share = python_share(batch_24)
    python_s, gtsam_s = batch_24["python_s"], batch_24["gtsam_s"] - batch_24["checkpoint_s"]
    return {
        "batch": [{k: b[k] for k in BATCH_KEYS} for b in batch],
        "batch_growth_exponent": growth_exponent(poses, walls),
        "isam2": latency["isam2"],
        "fixed_lag": fixed_lag,
        "ekf": latency["ekf"],
        "closed_form": latency["closed_form"],
        "side_by_side": compare,
        "python_overhead_fraction": share,
        "python_vs_gtsam": python_s / gtsam_s,
        "python_share_by_hours": {f"{b['hours']:g}": python_share(b) for b in batch},
        "python_share_with_checkpoints": batch_24["python_s"] / batch_24["wall_s"],
        "keyframing": key,
        "batch_before_fix_s": BEFORE_FIX,
        "heading_walk_check": {
            "hours": walk_hours,
            "heading_walk_deg_per_sqrt_h": walk,
            "rmse_m": small_walk["rmse_m"],
            "default_walk_rmse_m": by_hours.get(walk_hours, batch[-1])["rmse_m"],
            "aligned_rmse_m": small_walk["aligned_rmse_m"],
            "default_walk_aligned_rmse_m": by_hours.get(walk_hours, batch[-1])["aligned_rmse_m"],
        },
        "targets": {
            "batch_24h_s": {
                "target": TARGET_BATCH_24H_S,
                "measured": batch_24["wall_s"],
                "met": batch_24["wall_s"] <= TARGET_BATCH_24H_S,
                "hours": batch_24["hours"],  # 24 unless --hours scaled the lengths
            },
            "fixed_lag_p99_ms": {
                "target": TARGET_FIXED_LAG_P99_MS,
                "measured": fixed_lag["p99_ms"],
                "met": fixed_lag["p99_ms"] <= TARGET_FIXED_LAG_P99_MS and fixed_lag["memory_flat"],
            },
            "python_share": {
                "target": TARGET_PYTHON_SHARE,
                "measured": share,
                "met": share <= TARGET_PYTHON_SHARE,
            },
            "keyframe_rmse_ratio": {
                "target": TARGET_KEYFRAME_RMSE_RATIO,
                "measured": key["rmse_ratio"],
                "met": key["met"],
            },
            **compare_targets(compare),
        },
        "logs": {
            "generator": "benchmarks.speed_logs (synthetic: rasters, constant compass bias and speed scale, "
            "white DR noise, 1 m range noise)",
            "dr_rate_hz": LogSpec(hours=1.0).dr_rate_hz,
            "range_every_s": LogSpec(hours=1.0).range_every_s,
            "latency_hours": latency_hours,
        },
        "environment": _versions(),
        "loadavg_start": list(load_start),
        "loadavg_end": list(os.getloadavg()),
        "bench_wall_s": time.perf_counter() - started,
    }


def scaled(scale: float) -> dict[str, Any]:
    """:func:`measure`'s mission lengths times ``scale`` (``--hours``: short logs while developing).

    The output-writing log stays 15 minutes: its target is set for that length.
    """
    return {"batch_hours": tuple(h * scale for h in BATCH_HOURS), "latency_hours": LATENCY_HOURS * scale,
            "memory_hours": tuple(h * scale for h in MEMORY_HOURS), "keyframe_hours": KEYFRAME_HOURS * scale,
            "compare_hours": (COMPARE_HOURS[0] * scale, COMPARE_HOURS[1] * scale)}  # fmt: skip


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure and write ``speed.json`` and ``speed.md``.

    Args:
        out_dir: The results directory.
        options: ``options.hours`` scales every mission (:func:`scaled`); the executor is
            ignored: the measurements run one at a time on purpose, since parallel workers on
            the same cores would inflate every wall time.

    Returns:
        0 (the targets are reported, not enforced: a loaded shared machine would fail them spuriously).
    """
    scale = options.hours / REFERENCE_HOURS if options is not None and options.hours is not None else 1.0
    results = measure(**scaled(scale))
    with staged_files(out_dir) as stage:  # the JSON and its Markdown rendering arrive together
        (stage / RESULT_JSON).write_text(json.dumps(results, indent=2) + "\n")
        (stage / RESULT_MD).write_text(markdown(results))
    t = results["targets"]
    print(
        f"speed: 24 h batch {t['batch_24h_s']['measured']:.1f} s, fixed-lag p99 {t['fixed_lag_p99_ms']['measured']:.2f}"
        f" ms, python share {t['python_share']['measured']:.2f}, coopnav/plain {t['ratio_pair']['measured']:.2f} "
        f"(pair), {t['ratio_fleet']['measured']:.2f} (fleet), keyframe RMSE ratio "
        f"{t['keyframe_rmse_ratio']['measured']:.3f}; wrote {out_dir / RESULT_JSON}"
    )
    return 0

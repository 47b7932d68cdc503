"""``coopnav bench foreign``: every estimator on hand-built logs the simulator did not shape.

Four logs, each unlike ``sim/`` in one way users' logs are:

* ``ugv-low-noise``: two ground robots wandering a 40 m yard for 15 min, wheel
  odometry (1 % scale, 2 deg bias), 5 cm ranges at 1 Hz: a hundred times more
  precise than the AUV defaults assume;
* ``noise-x10``: AUVs whose ranges are ten times noisier (5 m) than their
  stated sigma (0.5 m);
* ``straight-run``: both vehicles on parallel straight lines, so the relative
  geometry has a mirror solution;
* ``start-apart``: the LV's DR origin 40 m from its true start (an unknown
  initial offset), which the default 1 m origin prior does not cover.

DR is the truth's velocity with a speed scale error, a compass bias and a small
heading random walk, integrated. Scores are the correction errors at the range
times: smoothed estimators asked after the whole log, the others as the stream
passes each time (:func:`benchmarks.estimators_bench.score`), with their NEES
(2 for an honest covariance). Beside coopnav's estimators, ``plain-gtsam`` is a
hand-written GTSAM script solving the same pair graph at coopnav's default numbers
(:mod:`benchmarks.plain_case`: Levenberg-Marquardt from DR, no global start, no
calibration): the floor a coopnav graph must reach on every log.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from benchmarks.estimator_cases import Case
from benchmarks.estimators_bench import score
from benchmarks.options import BenchOptions
from benchmarks.plain_case import plain_score
from benchmarks.published import publish_json_md
from coopnav.estimators import registry
from coopnav.eval import ErrorStats, distances
from coopnav.frames import FloatArray
from coopnav.io.tables import format_table
from coopnav.messages import Message, NavSample, RangeMeasurement

RESULT_STEM = "foreign"
#: The row of the hand-written GTSAM script (:mod:`benchmarks.plain_case`) on the same problem.
PLAIN = "plain-gtsam"
SEED = 7
#: Heading random walk of every DR here (deg/sqrt(s)): 0.12 deg/sqrt(h), inside the graphs' default.
WALK_DEG_PER_SQRT_S = 0.002


def integrate_dr(truth: FloatArray, scale: float, bias_deg: float, rng: np.random.Generator) -> FloatArray:
    """DR at 1 Hz from the true velocity with a speed scale error, compass bias and heading walk."""
    v = np.diff(truth, axis=0)
    walk = np.cumsum(rng.standard_normal(len(v))) * math.radians(WALK_DEG_PER_SQRT_S)
    b = math.radians(bias_deg) + walk
    c, s = np.cos(b), np.sin(b)
    turned = np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], -1) * (1.0 + scale)
    return np.vstack([truth[0], truth[0] + np.cumsum(turned, axis=0)])


def _tracks(name: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(t, lv, fv)`` true tracks of one log at 1 Hz."""
    if name == "ugv-low-noise":
        t = np.arange(0.0, 901.0)
        lv = np.stack([15 * np.sin(t / 60), 12 * np.sin(t / 45 + 1)], -1)
        fv = np.stack([10 * np.cos(t / 50) + 5, 14 * np.sin(t / 70) - 3], -1)
        return t, lv, fv
    if name == "noise-x10":
        t = np.arange(0.0, 3601.0)
        lv = np.stack([200 * np.sin(t / 300), 1.5 * t], -1)
        return t, lv, lv + np.stack([-150 + 60 * np.cos(t / 200), -80 + 60 * np.sin(t / 200)], -1)
    t = np.arange(0.0, 1801.0)
    if name == "straight-run":
        lv = np.stack([np.zeros_like(t), 1.5 * t], -1)
        return t, lv, lv + np.array([-60.0, -100.0])
    lv = np.stack([100 * np.sin(t / 200), 1.5 * t], -1)
    return t, lv, lv + np.stack([-120 + 40 * np.cos(t / 150), 40 * np.sin(t / 150)], -1)


#: Per log: stated range sigma, true range sigma (m), seconds between ranges, (LV, FV) scale and bias (deg).
LOGS: dict[str, tuple[float, float, int, tuple[float, float], tuple[float, float]]] = {
    "ugv-low-noise": (0.05, 0.05, 1, (0.01, -0.008), (2.0, -1.5)),
    "noise-x10": (0.5, 5.0, 15, (0.005, -0.004), (-3.0, 3.0)),
    "straight-run": (0.5, 0.5, 10, (0.003, -0.003), (-2.0, 2.0)),
    "start-apart": (0.5, 0.5, 10, (0.003, -0.003), (-2.0, 2.0)),
}
#: A range's stamp after the DR sample of its time (s).
RANGE_STAMP_S = 1e-3
#: ``start-apart``: the LV's DR origin minus its true start (40 m).
START_OFFSET_M = (32.0, -24.0)


def stream(
    t: FloatArray, lv_dr: FloatArray, fv_dr: FloatArray, idx: npt.NDArray[np.intp], measured: FloatArray, sigma: float
) -> tuple[Message, ...]:
    """What the FV has, in time order: both DRs at 1 Hz and a range at each of the samples ``idx``.

    Args:
        t: Sample times (s), ``(n,)``.
        lv_dr: The LV's DR positions there, ``(n, 2)``.
        fv_dr: The FV's, ``(n, 2)``.
        idx: The samples a range is taken at, ``(k,)``.
        measured: The measured ranges (m), ``(k,)``; clipped at 1 cm (a modem reports no negative range).
        sigma: The ranges' stated sigma (m).

    Returns:
        The messages; each range is stamped just after the DR sample of its time.
    """
    msgs: list[Message] = []
    for vehicle, d in (("lv", lv_dr), ("fv", fv_dr)):
        step = np.gradient(d, axis=0)
        heading, speed = np.arctan2(step[:, 1], step[:, 0]), np.hypot(step[:, 0], step[:, 1])
        msgs += [NavSample(float(ti), vehicle, float(p[0]), float(p[1]), 0.0, float(h), float(s))
                 for ti, p, h, s in zip(t, d, heading, speed, strict=True)]  # fmt: skip
    # A range is stamped just after the DR sample of its time, as a modem reply is.
    times = t[idx] + RANGE_STAMP_S
    msgs += [RangeMeasurement(float(ti), "fv", "lv", float(max(r, 0.01)), sigma)
             for ti, r in zip(times, measured, strict=True)]  # fmt: skip
    msgs.sort(key=lambda m: float(getattr(m, "t", 0.0)))
    return tuple(msgs)


def case(name: str, seed: int = SEED) -> Case:
    """One hand-built log as a scored case.

    Args:
        name: A key of :data:`LOGS`.
        seed: The random numbers' seed.

    Returns:
        The case (no Cramér-Rao bound: its ``crlb`` is NaN).
    """
    sigma, true_sigma, every, scales, biases = LOGS[name]
    rng = np.random.default_rng(seed)
    t, lv, fv = _tracks(name)
    drs = [integrate_dr(x, sc, bi, rng) for x, sc, bi in zip((lv, fv), scales, biases, strict=True)]
    if name == "start-apart":
        drs[0] = drs[0] + np.array(START_OFFSET_M)
    idx = np.arange(every, t.size, every)
    measured = np.linalg.norm(lv[idx] - fv[idx], axis=-1) + true_sigma * rng.standard_normal(idx.size)
    msgs = stream(t, drs[0], drs[1], idx, measured, sigma)
    truth = (lv[idx] - drs[0][idx]) - (fv[idx] - drs[1][idx])
    return Case(msgs, t[idx] + RANGE_STAMP_S, truth, np.full((idx.size, 2, 2), np.nan))


def measure() -> dict[str, Any]:
    """Score every registered estimator on every log."""
    started = time.perf_counter()
    results: dict[str, Any] = {}
    for name in LOGS:
        c = case(name)
        # No correction at all is DR's error: the truth's own length.
        dr = ErrorStats.of(distances(np.zeros_like(c.truth), c.truth))
        row: dict[str, Any] = {"dr_rmse_m": dr.rmse, "ranges": int(c.times.size)}
        scores = {**score(c), PLAIN: plain_score(c)}
        for est, s in scores.items():
            nees = np.asarray(s["nees"])
            finite = nees[np.isfinite(nees)]
            stats = ErrorStats.of(s["errors"])
            row[est] = {**stats.as_dict(names=("rmse", "final", "max")),
                        "nees_mean": float(finite.mean()) if finite.size else None, "wall_s": s["wall_s"]}  # fmt: skip
        results[name] = row
    logs = {n: {"stated_sigma_m": v[0], "true_sigma_m": v[1], "range_every_s": v[2]} for n, v in LOGS.items()}
    return {"seed": SEED, "logs": logs, "results": results, "wall_s": time.perf_counter() - started}


def table_rows(results: dict[str, Any]) -> list[dict[str, object]]:
    """One row per log and estimator: RMSE, final, max (m) and NEES, beside DR's RMSE."""
    return [{"log": log, "estimator": est, "dr_rmse_m": row["dr_rmse_m"], "rmse_m": row[est]["rmse_m"],
             "final_m": row[est]["final_m"], "max_m": row[est]["max_m"], "nees_mean": row[est]["nees_mean"]}
            for log, row in results.items() for est in (*registry.names(), PLAIN)]  # fmt: skip


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure, write ``foreign.json`` and ``foreign.md``, print the table.

    Args:
        out_dir: The results directory.
        options: Unused (four logs, one process).

    Returns:
        0 (nothing here is a goal yet).
    """
    del options
    measured = measure()
    table = format_table(table_rows(measured["results"]))
    md = f"# Estimators on logs the simulator did not shape\n\nSee benchmarks/foreign_bench.py.\n\n```\n{table}```\n"
    publish_json_md(out_dir, RESULT_STEM, measured, md, table)
    return 0

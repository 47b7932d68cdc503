"""``coopnav bench calibration``: the batch graph's self-calibrated noise models against the truth.

Three classes of log whose true noise differs from the graph's AUV defaults
(0.2 % / 0.1 % of distance, 0.5 deg/sqrt(h), each range's stated sigma of 0.5 m)
by ten times either way, on :mod:`benchmarks.foreign_bench`'s tracks:

* ``ground-robot``: the 40 m yard, 15 min; 2 % / 1 % odometry noise, a 5 % odometry
  scale error, a 10 deg/sqrt(h) heading walk, 0.05 m ranges every 2 s (stated 0.5 m);
* ``auv``: the 1 h, 1.5 m/s transit; noise 1.2 times the defaults, 0.5 % scale, 0.5 m ranges;
* ``sloppy-modem``: the same transit at the default odometry noise, 5 m ranges (stated 0.5 m).

DR is generated the way the graph models it, so the true values are the graph's
own parameters: between two range times (the keyframes) the vehicle carries one
along/cross error per DR metre and one heading offset (the compass bias plus a
random walk stepped at each range), its DR is ``(1 + s)`` times the truth's, and its
logged heading is the true course plus the heading offset.

Each log is smoothed four ways: ``true-noise`` (told the true noise and its own
odometry scales calibrated, :func:`~coopnav.estimators.graph.pair.calibrate_log`
with ``noise=False``: the fair reference, as no log tells its scales),
``true-all`` (told the true noise and the true scales too), ``defaults``, and
``calibrated`` (noise and scales calibrated from the defaults); scores are the
correction errors at the range times with their NEES, and the wall times of the
defaults and the calibrated smoother (reading the log, solving, calibrating and
the estimates) give the cost of calibrating. Goals (issue 12): every calibrated
value within 30 % of the truth (a scale: within 30 % of its size), the calibrated
RMSE within 10 % of the true-noise one. Plaza1/2: :mod:`benchmarks.plaza_bench`.
The logs are made by :mod:`benchmarks.calibration_logs`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.calibration_logs import CLASSES, PAIR, SEED, STATED_SIGMA_M, LogClass, case, held_dr
from benchmarks.estimator_cases import Case
from benchmarks.options import BenchOptions
from benchmarks.published import publish_json_md
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph.calibrate import Calibration
from coopnav.estimators.graph.pair import calibrate_log
from coopnav.eval import ErrorStats, distances, nees
from coopnav.io.tables import format_table

# The logs are benchmarks.calibration_logs'; importers take them from here too.
__all__ = ["CLASSES", "STATED_SIGMA_M", "LogClass", "case", "goals", "held_dr", "measure", "run"]

RESULT_STEM = "calibration"
#: Goals (issue 12): calibrated values within 30 % of the truth, RMSE within 10 % of the true-noise smoother's.
VALUE_GOAL = 0.30
RMSE_GOAL = 0.10


def true_config(name: str, *, scales: bool = True) -> GraphConfig:
    """The graph told the log's true noise (and its true odometry scales, if ``scales``)."""
    cls = CLASSES[name]
    told = dict(zip(("lv", "fv"), cls.scales, strict=True)) if scales else {}
    return GraphConfig(pair=PAIR, odometry=cls.odometry, odometry_scale=told,
                       range_sigma_by_link={"fv~lv": cls.range_sigma_m}, calibrate="off")  # fmt: skip


def scored(c: Case, graph: PairGraph, started: float) -> dict[str, Any]:
    """A solved graph's RMSE, final and max error (m), mean NEES at the range times, and wall time."""
    estimates = [graph.estimate(float(t)) for t in c.times]
    wall = time.perf_counter() - started
    errors = distances(np.array([e.offset for e in estimates]), c.truth)
    stats = ErrorStats.of(errors).as_dict(names=("rmse", "final", "max"))
    return {
        **stats,
        "nees_mean": float(np.mean([nees(e, x) for e, x in zip(estimates, c.truth, strict=True)])),
        "wall_s": wall,
    }


def smooth(c: Case, config: GraphConfig) -> dict[str, Any]:
    """The batch graph over a case, as given (:func:`scored`)."""
    started = time.perf_counter()
    graph = PairGraph(config)
    for msg in c.stream:
        graph.add(msg)
    graph.finalize()
    return scored(c, graph, started)


def calibrated(c: Case, config: GraphConfig, *, noise: bool = True, **kw: Any) -> tuple[Calibration, dict[str, Any]]:
    """The calibrated batch graph over a case: the calibration and its smoother's scores."""
    started = time.perf_counter()
    cal = calibrate_log(c.stream, config, noise=noise, **kw)
    return cal, scored(c, cal.graph, started)


def _truth_values(name: str) -> dict[str, float]:
    cls = CLASSES[name]
    out = {"range_sigma.fv~lv": cls.range_sigma_m}
    for vehicle, s in zip(("lv", "fv"), cls.scales, strict=True):
        out[f"odometry_scale.{vehicle}"] = s
        for kind, value in (("along", cls.odometry.along_sigma_frac), ("cross", cls.odometry.cross_sigma_frac),
                            ("heading", cls.odometry.heading_walk_deg_per_sqrt_h)):  # fmt: skip
            out[f"odometry.{vehicle}.{kind}"] = value
    return out


def compare(cal: Calibration, truth: dict[str, float]) -> dict[str, dict[str, Any]]:
    """Each calibrated value beside the truth: its relative error and its error in standard errors."""
    out: dict[str, dict[str, Any]] = {}
    for key, est in cal.estimates.items():
        true = truth[key]
        rel = abs(est.value - true) / abs(true) if true else math.inf
        out[key] = {"true": true, "calibrated": est.value, "sigma": est.sigma, "redundancy": est.redundancy,
                    "calibrated_group": est.calibrated, "pool": est.pool, "bounded": est.bounded, "rel_error": rel,
                    "z": (est.value - true) / est.sigma if est.sigma > 0 else math.inf}  # fmt: skip
    return out


def measure_class(name: str, seed: int = SEED, max_iterations: int | None = None) -> dict[str, Any]:
    """One class: the calibration against the truth, and the three smoothers' scores."""
    c = case(name, seed)
    kw: dict[str, Any] = {} if max_iterations is None else {"max_iterations": max_iterations}
    defaults = smooth(c, GraphConfig(pair=PAIR, calibrate="off"))
    cal, scores = calibrated(c, GraphConfig(pair=PAIR), **kw)
    _, fair = calibrated(c, true_config(name, scales=False), noise=False, **kw)
    return {"values": compare(cal, _truth_values(name)), "iterations": cal.iterations, "converged": cal.converged,
            "method": cal.method, "speed_ratio": scores["wall_s"] / defaults["wall_s"],
            "smoothers": {"true-noise": fair, "true-all": smooth(c, true_config(name)), "defaults": defaults,
                          "calibrated": scores}}  # fmt: skip


def goals(row: dict[str, Any]) -> list[str]:
    """The goals a class misses (empty: all met)."""
    missed = [f"{k}: {v['rel_error']:.0%} off" for k, v in row["values"].items()
              if v["calibrated_group"] and v["rel_error"] > VALUE_GOAL]  # fmt: skip
    sm = row["smoothers"]
    if sm["calibrated"]["rmse_m"] > (1.0 + RMSE_GOAL) * sm["true-noise"]["rmse_m"]:
        missed.append(f"RMSE {sm['calibrated']['rmse_m']:.3f} m vs true-noise {sm['true-noise']['rmse_m']:.3f} m")
    return missed


def table_rows(results: dict[str, Any]) -> tuple[list[dict[str, object]], list[dict[str, object]]]:
    """The values table and the smoothers table."""
    values = [{"log": log, "value": k, "true": v["true"], "calibrated": v["calibrated"], "sigma": v["sigma"],
               "rel_error": v["rel_error"], "redundancy": v["redundancy"], "pool": v["pool"]}
              for log, row in results.items() for k, v in row["values"].items()]  # fmt: skip
    smoothers = [{"log": log, "smoother": s, "rmse_m": r["rmse_m"], "final_m": r["final_m"], "max_m": r["max_m"],
                  "nees_mean": r["nees_mean"], "wall_s": r["wall_s"]}
                 for log, row in results.items() for s, r in row["smoothers"].items()]  # fmt: skip
    return values, smoothers


def measure(names: Sequence[str] = tuple(CLASSES)) -> dict[str, Any]:
    """Every class."""
    started = time.perf_counter()
    results = {n: measure_class(n) for n in names}
    return {"seed": SEED, "results": results, "wall_s": time.perf_counter() - started}


def markdown(measured: dict[str, Any]) -> tuple[str, str]:
    """``calibration.md`` from the measured results, and the summary printed."""
    values, smoothers = table_rows(measured["results"])
    missed = {log: goals(row) for log, row in measured["results"].items()}
    text = format_table(values) + "\n" + format_table(smoothers)
    lines = [f"- {log}: " + ("all goals met" if not m else "; ".join(m))
             + f" (calibrated / defaults wall time: {measured['results'][log]['speed_ratio']:.1f}x)"
             for log, m in missed.items()]  # fmt: skip
    pooled = [f"- {log}: " + ", ".join(f"{k} -> {v['pool']}" for k, v in row["values"].items()
                                       if v["pool"] not in (k, k.replace("range_sigma.", "range.")))
              for log, row in measured["results"].items()]  # fmt: skip
    md = ("# Self-calibrated noise models\n\nSee benchmarks/calibration_bench.py (and the module docstring of "
          "coopnav/estimators/graph/calibrate/pooling.py for the pooling rule).\n\n```\n" + text + "```\n\n"
          + "\n".join(lines) + "\n\nGroups too weak alone (r < 8), and the pool whose factor they took:\n\n"
          + "\n".join(pooled) + "\n\n" + "\n".join(NOTES) + "\n")  # fmt: skip
    return md, text + "\n".join(lines)


NOTES = [
    "## Reading the tables",
    "",
    "- `true-noise` is the fair reference: told the true noise, its odometry scales calibrated (no log "
    "tells them). `true-all` is also told the true scales (the first cut's reference). One seed per class: "
    "the RMSEs move by some 20 % between seeds, so a calibrated RMSE below `true-all` is luck, not skill.",
    "- `sigma` and `redundancy` are those of the pool whose factor the value took; a value pooled with "
    "others keeps the defaults' ratio to them (ground robot: its cross track and the FV's heading share the "
    "all-odometry factor, so the FV heading, 20 times its default where cross track is 10, reads 41 % low).",
    "- The odometry scales of the sloppy-modem log (0.3 %) are a third of their standard error (0.9 %): "
    "5 m ranges cannot see them, and the 30 % goal on them is out of reach of any estimator.",
    "- `wall_s` and the ratio: the whole smoother (reading the log, the global start and branch checks, "
    "solving, calibrating, the estimates). The calibrated one builds the graph once and then re-noises its "
    "factors in place (coopnav/estimators/graph/terms.py) and solves from the previous solution; the branch "
    "is searched once in the build and checked once more at the end. Measured with other jobs on the "
    "machine, so the seconds are loose; the first cut rebuilt the graph every iteration (20-40x).",
    "",
    "## Bounds and the exact log",
    "",
    "Every variance moves at most 100x per step and 1e4x per calibration from its start (a sigma 100 times "
    "up or down). tests/coopnav/pipeline/test_replay.py's exact log (the first cut's 15 m bug no longer "
    "happens on this main: 62 nm before, 33 nm now) ends with every sigma at a hundredth of its start and a "
    "smallest correction sd of 1.2 mm, not zero.",
    "",
    "## Plaza1 / Plaza2",
    "",
    "Measured by `coopnav bench plaza` (its `fg-batch-defaults` row, in `plaza.md`): `coopnav smooth "
    "plaza1.pyfg` with no settings at all. The fleet batch calibrates there because its ranges reach fixed "
    "beacons, a length standard, and with them it also estimates a common range scale "
    '(`ranges.scale="auto"`): the ranges read 6.5 % long, and without that unknown the calibration '
    "turns the misfit into odometry scales of -6.2 % / -6.6 % and per-beacon sigmas of 0.6-3.8 m. "
    "Plaza2's gyro walks about 120 times the default heading walk, past the 100x bound, so its heading "
    "walk ends at the bound (50 deg/sqrt(h)).",
]


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure, write ``calibration.json`` and ``calibration.md``, print the tables.

    Args:
        out_dir: The results directory.
        options: Unused (three logs, one process).

    Returns:
        0 if every goal is met, else 1.
    """
    del options
    measured = measure()
    md, summary = markdown(measured)
    publish_json_md(out_dir, RESULT_STEM, measured, md, summary + "\n")
    missed = [goals(row) for row in measured["results"].values()]
    return 0 if not any(missed) else 1

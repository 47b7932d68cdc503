"""``coopnav bench robustness``: every estimator against an unknown start, spurious ranges and a mirror ambiguity.

Issue 12's "must show": the cases of :mod:`benchmarks.robustness_cases` (the
LV's DR origin 0-200 m off at 8 bearings with the FV flying straight, turning
or rastering; a 15 km first range; 20 % spurious ranges), every registry
estimator scored on each by :func:`benchmarks.estimators_bench.score` (smoothed
estimators asked after the log, filters as it passes). Per estimator and case
group it prints pass or fail for four goals:

* ``crlb``: every case ends within ``CRLB_SIGMAS`` x the CRLB-scale error (the
  offset bound plus the heading walk, :func:`benchmarks.robustness_cases.build`).
  On the straight run a final estimate flagged ``ambiguous`` passes: the bound is
  local and cannot see the mirror branch.
* ``dr``: no case ends, or has an RMSE, beyond dead reckoning's (no correction).
* ``honest`` (straight run only): every final estimate is flagged ``ambiguous``
  or its covariance covers its error (NEES within the 3-sigma-equivalent
  ellipse, probability :data:`HONEST_P`): never small-covariance and wrong.
* ``consistent``: the mean of the cases' final NEES (one per case: independent)
  lies inside its chi-square 95 % interval (:mod:`coopnav.consistency`).

Writes ``robustness.json`` (every case's numbers, the groups' summaries and
goals) and ``robustness.md``; returns 1 while any goal is missed. ``--groups``
and ``--stride`` run a reproducible part (:mod:`benchmarks.robustness_selection`),
which both files name at their top.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import robustness_cases as rc
from benchmarks.estimators_bench import score
from benchmarks.options import BenchOptions
from benchmarks.robustness_selection import Selection
from coopnav.consistency import Consistency, ellipse_quantile
from coopnav.estimators import registry
from coopnav.eval import ErrorStats
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_table

RESULT_JSON = "robustness.json"
RESULT_MD = "robustness.md"
#: A case ends "within the bound" inside this many CRLB-scale errors.
CRLB_SIGMAS = 3.0
#: The ellipse an honest covariance must hold its error in: a 1-D 3-sigma's probability, 0.9973.
HONEST_P = math.erf(3.0 / math.sqrt(2.0))
GOALS = ("crlb", "dr", "honest", "consistent")


def run_case(spec: rc.Spec) -> dict[str, Any]:
    """Build and score one case (module level: the parallel executor runs it in a worker).

    Args:
        spec: The case.

    Returns:
        The case's fields, DR's and the bound's final and RMS errors, and per estimator
        its final and RMS error, final NEES and status, ellipse hits and ambiguous count.
    """
    built = rc.build(spec)
    dr = ErrorStats.of(np.hypot(built.case.truth[:, 0], built.case.truth[:, 1]))  # no correction: the truth itself
    q95 = ellipse_quantile()
    out: dict[str, Any] = {**rc.describe(spec), "ranges": int(built.case.times.size),
                           "dr_final_m": dr.final, "dr_rmse_m": dr.rmse,
                           "crlb_final_m": float(built.crlb_scale_m[-1]),
                           "crlb_rmse_m": float(np.sqrt(np.mean(built.crlb_scale_m**2))), "estimators": {}}  # fmt: skip
    for name, s in score(built.case).items():
        stats, nees = ErrorStats.of(s["errors"]), np.asarray(s["nees"])
        out["estimators"][name] = {"final_m": stats.final, "rmse_m": stats.rmse, "nees_final": float(nees[-1]),
                                   "status_final": s["status"][-1], "inside_95": int(np.count_nonzero(nees <= q95)),
                                   "ambiguous": sum(st == "ambiguous" for st in s["status"]),
                                   "estimates": int(nees.size), "wall_s": s["wall_s"]}  # fmt: skip
    return out


def _passes(group: str, case: dict[str, Any], name: str) -> dict[str, bool]:
    """Which per-case goals one estimator meets on one case."""
    e = case["estimators"][name]
    flagged = e["status_final"] == "ambiguous"
    mirror_ok = group == "straight" and flagged
    out = {"crlb": e["final_m"] <= CRLB_SIGMAS * case["crlb_final_m"] or mirror_ok,
           "dr": e["final_m"] <= case["dr_final_m"] and e["rmse_m"] <= case["dr_rmse_m"]}  # fmt: skip
    if group == "straight":
        out["honest"] = flagged or e["nees_final"] <= ellipse_quantile(HONEST_P)
    return out


def summarise(cases: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per group and estimator: the error, bound and consistency numbers, and the goals.

    Args:
        cases: :func:`run_case`'s results.

    Returns:
        ``{group: {estimator: summary}}``; each goal is ``{"passed": k, "of": n, "met": bool}``.
    """
    out: dict[str, dict[str, Any]] = {}
    for group in rc.GROUPS:
        mine = [c for c in cases if c["group"] == group]
        if not mine:
            continue
        out[group] = {}
        for name in registry.names():
            per = [c["estimators"][name] for c in mine]
            passes = [_passes(group, c, name) for c in mine]
            goals = {g: {"passed": sum(p[g] for p in passes), "of": len(mine)} for g in passes[0]}
            consistency = Consistency.of([e["nees_final"] for e in per])
            goals["consistent"] = {"passed": int(consistency.consistent), "of": 1}
            estimates = sum(e["estimates"] for e in per)
            out[group][name] = {
                "cases": len(mine),
                "final_median_m": statistics.median(e["final_m"] for e in per),
                "final_max_m": max(e["final_m"] for e in per),
                "rmse_median_m": statistics.median(e["rmse_m"] for e in per),
                "dr_final_median_m": statistics.median(c["dr_final_m"] for c in mine),
                "crlb_final_median_m": statistics.median(c["crlb_final_m"] for c in mine),
                "coverage_95": sum(e["inside_95"] for e in per) / estimates,
                "ambiguous_fraction": sum(e["ambiguous"] for e in per) / estimates,
                **consistency.as_dict("final_"),
                "goals": {g: {**v, "met": v["passed"] == v["of"]} for g, v in goals.items()},
            }
    return out


def measure(
    specs: Sequence[rc.Spec], options: BenchOptions | None = None, selection: Selection | None = None
) -> dict[str, Any]:
    """Run every case on the options' executor and summarise.

    Args:
        specs: The cases (:func:`benchmarks.robustness_cases.specs`, or a selection's pick of them).
        options: Where the cases run (default: a local process pool).
        selection: What picked them, recorded in the settings (default: the groups they are from).

    Returns:
        ``robustness.json``'s content.
    """
    started = time.perf_counter()
    cases = (options or BenchOptions()).parallel.map(run_case, list(specs))
    settings = {"duration_s": specs[0].duration_s, "range_every_s": rc.RANGE_EVERY_S,
                "range_sigma_m": rc.RANGE_SIGMA_M, "offsets_m": sorted({s.offset_m for s in specs}),
                "spurious_first_m": rc.SPURIOUS_FIRST_M, "spurious_rate": rc.SPURIOUS_RATE,
                "spurious_max_m": rc.SPURIOUS_MAX_M, "crlb_sigmas": CRLB_SIGMAS, "honest_p": HONEST_P}  # fmt: skip
    chosen = selection or Selection(tuple(g for g in rc.GROUPS if any(s.group == g for s in specs)))
    settings["selection"] = chosen.describe(len(specs), len(rc.specs()))
    return {"settings": settings, "groups": summarise(cases), "cases": cases, "wall_s": time.perf_counter() - started}


def goal_rows(groups: dict[str, dict[str, Any]]) -> list[dict[str, object]]:
    """One row per group and estimator: errors, bound, consistency, and each goal as ``k/n`` or ``FAIL k/n``."""
    rows: list[dict[str, object]] = []
    for group, per in groups.items():
        for name, v in per.items():
            lo, hi = v["final_nees_interval"]
            row: dict[str, object] = {"group": group, "estimator": name, "cases": v["cases"],
                                      "final_med_m": v["final_median_m"], "final_max_m": v["final_max_m"],
                                      "rmse_med_m": v["rmse_median_m"],
                                      "dr_final_m": v["dr_final_median_m"], "crlb_m": v["crlb_final_median_m"],
                                      "nees_final": v["final_nees_mean"], "nees_95": f"[{lo:.2f}, {hi:.2f}]",
                                      "coverage_95": v["coverage_95"],
                                      "ambiguous": v["ambiguous_fraction"]}  # fmt: skip
            for g in GOALS:
                got = v["goals"].get(g)
                row[g] = "-" if got is None else f"{'pass' if got['met'] else 'FAIL'} {got['passed']}/{got['of']}"
            rows.append(row)
    return rows


def offset_rows(cases: Sequence[dict[str, Any]]) -> list[dict[str, object]]:
    """Median final error over the bearings, per group and offset: DR's, the bound's and each estimator's."""
    rows: list[dict[str, object]] = []
    keys = sorted({(rc.GROUPS.index(c["group"]), c["offset_m"]) for c in cases})
    for gi, offset in keys:
        mine = [c for c in cases if c["group"] == rc.GROUPS[gi] and c["offset_m"] == offset]
        row: dict[str, object] = {"group": rc.GROUPS[gi], "offset_m": offset, "cases": len(mine),
                                  "dr": statistics.median(c["dr_final_m"] for c in mine),
                                  "crlb": statistics.median(c["crlb_final_m"] for c in mine)}  # fmt: skip
        row |= {n: statistics.median(c["estimators"][n]["final_m"] for c in mine) for n in registry.names()}
        rows.append(row)
    return rows


def selection_line(settings: dict[str, Any]) -> str:
    """The Markdown's line naming the cases run: the whole benchmark, or which part of it."""
    sel = settings.get("selection")
    if sel is None or sel["whole"]:
        return "The whole benchmark: every case."
    return (f"**A part of the benchmark, not its whole result**: {sel['cases']} of its {sel['of']} cases "
            f"(groups {', '.join(sel['groups'])}; one case in {sel['stride']} of each group, "
            f"`--groups {','.join(sel['groups'])} --stride {sel['stride']}`).")  # fmt: skip


def markdown(measured: dict[str, Any]) -> str:
    """``robustness.md``: which cases ran, the goals table and the final errors by offset."""
    s = measured["settings"]
    return "\n".join([
        "# Estimators against an unknown start, spurious ranges and a mirror ambiguity", "",
        selection_line(s), "",
        f"`coopnav bench robustness` (see `benchmarks/robustness_bench.py`, cases in `robustness_cases.py`): "
        f"{len(measured['cases'])} logs of {s['duration_s'] / 60:.0f} min, a {s['range_sigma_m']} m range every "
        f"{s['range_every_s']} s. Goals: `crlb` ends within {s['crlb_sigmas']:g} x the CRLB-scale error (`crlb_m`: "
        "the bound with the offset unknown, plus the heading walk's DR error); `dr` never ends or averages beyond "
        "DR's error; `honest` (straight run) flags the end `ambiguous` or covers its error (NEES inside the "
        f"{s['honest_p']:.4f} ellipse); `consistent`: the mean final NEES lies in its chi-square 95 % interval. "
        "Errors are the correction's final errors and RMSE (m), medians (and the largest) over the group's "
        "cases; `nees_final` is the mean NEES of the cases' final estimates with its 95 % interval `nees_95`; "
        "`coverage_95` (inside the 95 % ellipse) and `ambiguous` (flagged so) are fractions of all estimates.",
        "",
        "```", format_table(goal_rows(measured["groups"])).rstrip(), "```", "",
        "Median final error (m) over the bearings, by offset of the LV's DR origin:", "",
        "```", format_table(offset_rows(measured["cases"])).rstrip(), "```", "",
    ])  # fmt: skip


def write(measured: dict[str, Any], out_dir: Path) -> None:
    """Write ``robustness.json`` and ``robustness.md`` together (staged, then moved in)."""
    with staged_files(out_dir) as stage:
        (stage / RESULT_JSON).write_text(json.dumps(measured, indent=1) + "\n")
        (stage / RESULT_MD).write_text(markdown(measured))


def rewrite(out_dir: Path) -> None:
    """Re-render ``robustness.md`` (and re-save the JSON) from the saved numbers, measuring nothing.

    Args:
        out_dir: The results directory holding ``robustness.json``.
    """
    write(json.loads((out_dir / RESULT_JSON).read_text()), out_dir)


def missed(groups: dict[str, dict[str, Any]]) -> list[str]:
    """Every missed goal as ``group/estimator/goal``."""
    return [f"{g}/{n}/{goal}" for g, per in groups.items() for n, v in per.items()
            for goal, got in v["goals"].items() if not got["met"]]  # fmt: skip


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure every case, write the results, print the goals table.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options (default: a local process pool; ``groups`` and
            ``stride``: which cases, default all).

    Returns:
        0 when every goal is met, else 1.
    """
    opts = options or BenchOptions()
    selection = Selection.of(opts.groups, opts.stride)
    measured = measure(selection.pick(rc.specs()), opts, selection)
    write(measured, out_dir)
    print(format_table(goal_rows(measured["groups"])), end="")
    print(selection_line(measured["settings"]))
    misses = missed(measured["groups"])
    print(f"robustness: {measured['wall_s']:.0f} s; {len(misses)} goals missed; wrote {out_dir}/{RESULT_JSON}")
    return 1 if misses else 0

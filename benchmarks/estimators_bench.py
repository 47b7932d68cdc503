"""``coopnav bench estimators``: every estimator on three scenarios, against truth and the CRLB.

Writes ``estimators.json`` (``{scenario: {estimator: {residual_mean_m,
residual_p95_m, rmse_m, crlb_rmse_m, converged_fraction, wall_s, ...}}}``),
``estimators.md`` (the table) and ``estimators.png`` (RMSE per estimator and
scenario with the bound), all or nothing. The simulator seeds run on ``coopnav bench``'s
``--executor`` (a local process pool by default); each seed's numbers come from its seed
alone, so every executor gives the same numbers (only the wall times differ).

A run counts as converged when its final error is within
``max(CONVERGED_FLOOR_M, CONVERGED_SIGMAS x its CRLB RMSE)``: a wrong minimum
misses by tens or hundreds of metres, far outside either.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from benchmarks.estimator_cases import Case, sim_case, sim_scenario, study_cases
from benchmarks.options import BenchOptions
from benchmarks.published import result_json, stage_json_md
from coopnav.consistency import Consistency, ellipse_coverage, nees
from coopnav.crlb import crlb_rmse_m
from coopnav.estimators import registry
from coopnav.estimators.protocol import Estimator, Pair
from coopnav.eval import ErrorStats, distances
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_table
from coopnav.messages import Message, RelativeEstimate, StatusReport
from coopnav.models.drift import DriftPrior
from coopnav.parallel import ParallelConfig
from coopnav.plots.render import figure_bytes

_LOG = logging.getLogger(__name__)
PRIOR = DriftPrior()
#: The registry's estimators, made for the simulator's pair.
PAIR = Pair(fv="fv", lv="lv")
SIM_SEEDS = 100
CONVERGED_FLOOR_M = 10.0
CONVERGED_SIGMAS = 5.0
_P95 = 95.0


def _clock(msg: Message) -> float:
    """When a message is in hand: a report's arrival, a sample's or a range's own time."""
    return msg.t_received if isinstance(msg, StatusReport) else float(getattr(msg, "t", -math.inf))


def run_estimator(est: Estimator, case: Case) -> list[RelativeEstimate]:
    """Smoothed estimators are asked after the whole log; the others as the stream passes each score time."""
    if est.smoothed:
        for msg in case.stream:
            est.add(msg)
        est.finalize()
        return [est.estimate(float(t)) for t in case.times]
    out: list[RelativeEstimate] = []
    pending = [float(t) for t in case.times]
    for msg in case.stream:
        while pending and _clock(msg) > pending[0]:
            out.append(est.estimate(pending.pop(0)))
        est.add(msg)
    return out + [est.estimate(t) for t in pending]


def score(case: Case) -> dict[str, dict[str, Any]]:
    """Run every estimator on one case.

    Args:
        case: The case.

    Returns:
        Per estimator: the errors at the score times, its NEES and estimates' statuses there, its wall time.
    """
    out = {}
    for name in registry.names():
        started = time.perf_counter()
        estimates = run_estimator(registry.make_estimator(name, PAIR), case)
        wall = time.perf_counter() - started
        offsets = np.array([e.offset for e in estimates])
        nees_values = [nees(e, c) for e, c in zip(estimates, case.truth, strict=True)]
        out[name] = {"errors": distances(offsets, case.truth).tolist(), "nees": nees_values,
                     "status": [e.status for e in estimates], "wall_s": wall}  # fmt: skip
    return out


#: One simulator run: spurious ranges or not, the seed, and a shorter duration (s; tests) or None.
SimSeed = tuple[bool, int, float | None]


def sim_seed(job: SimSeed) -> tuple[dict[str, dict[str, Any]], list[float]]:
    """Simulate and score one seed (module level, so a process pool or Ray can run it).

    Args:
        job: ``(spurious, seed, duration_s)``; the seed alone decides the run's random numbers.

    Returns:
        The per-estimator scores and the CRLB RMSE at each score time.
    """
    spurious, seed, duration_s = job
    case = sim_case(sim_scenario(spurious).with_overrides(duration_s=duration_s), seed, PRIOR)
    return score(case), crlb_rmse_m(case.crlb).tolist()


def summarise(runs: list[tuple[dict[str, dict[str, Any]], list[float]]]) -> dict[str, dict[str, Any]]:
    """The benchmark's numbers for one scenario from its runs.

    Args:
        runs: Per run: the per-estimator scores and the CRLB RMSE at each score time.

    Returns:
        Per estimator: ``residual_mean_m``, ``residual_p95_m``, ``rmse_m``,
        ``crlb_rmse_m``, ``converged_fraction``, ``wall_s``, ``nees_mean``, ``runs``, and the
        consistency numbers (:mod:`coopnav.consistency`): ``coverage_95`` (every estimate inside
        its 95 % ellipse, over all runs) and, over the runs' final estimates (one per run, so
        independent), ``final_nees_mean`` with its chi-square 95 % interval
        ``final_nees_interval`` and whether it lies inside (``final_consistent``).
    """
    out = {}
    crlb = ErrorStats.of(np.concatenate([np.asarray(c) for _, c in runs]))
    final_crlb = np.array([c[-1] for _, c in runs])
    for name in registry.names():
        errs = np.concatenate([np.asarray(s[name]["errors"]) for s, _ in runs])
        stats = ErrorStats.of(errs)
        final = np.array([s[name]["errors"][-1] for s, _ in runs])
        nees_all = np.concatenate([np.asarray(s[name]["nees"]) for s, _ in runs])
        ok = final <= np.maximum(CONVERGED_FLOOR_M, CONVERGED_SIGMAS * final_crlb)
        out[name] = {
            "residual_mean_m": stats.mean,
            "residual_p95_m": float(np.percentile(errs, _P95)),
            "rmse_m": stats.rmse,
            "crlb_rmse_m": crlb.rmse,
            "converged_fraction": float(ok.mean()),
            "wall_s": float(np.mean([s[name]["wall_s"] for s, _ in runs])),
            "nees_mean": float(np.mean(nees_all[np.isfinite(nees_all)])) if np.isfinite(nees_all).any() else math.inf,
            "runs": len(runs),
            "coverage_95": ellipse_coverage(nees_all),
            # The estimates of one run share its errors: only the runs' last ones are independent.
            **Consistency.of([s[name]["nees"][-1] for s, _ in runs]).as_dict("final_"),
        }
    return out


def measure(
    seeds: int = SIM_SEEDS, parallel: ParallelConfig | None = None, duration_s: float | None = None
) -> dict[str, Any]:
    """Run every scenario.

    Args:
        seeds: Seeds of each simulator scenario.
        parallel: Where the seeds run (default: a local process pool).
        duration_s: Shorten the simulator runs to this (s; tests).

    Returns:
        The results (``estimators.json``'s content plus run details).
    """
    started = time.perf_counter()
    results: dict[str, Any] = {}
    study = [(score(c), crlb_rmse_m(c.crlb).tolist()) for c in study_cases(PRIOR)]
    results["thesis-study"] = summarise(study)
    where = parallel or ParallelConfig()
    for name, spurious in (("sim-correction", False), ("sim-correction-spurious", True)):
        runs = where.map(sim_seed, [(spurious, s, duration_s) for s in range(seeds)])
        results[name] = summarise(runs)
        _LOG.info("%s: %d seeds done after %.0f s", name, seeds, time.perf_counter() - started)
    return {"results": results, "seeds": seeds, "wall_s": time.perf_counter() - started,
            "converged_rule": f"final error <= max({CONVERGED_FLOOR_M} m, {CONVERGED_SIGMAS} x CRLB RMSE)"}  # fmt: skip


def table_rows(results: dict[str, dict[str, dict[str, Any]]]) -> list[dict[str, object]]:
    """The markdown/console table: one row per scenario and estimator."""
    cols = ("residual_mean_m", "residual_p95_m", "rmse_m", "crlb_rmse_m", "converged_fraction", "nees_mean",
            "coverage_95", "final_nees_mean")  # fmt: skip
    return [
        {"scenario": s, "estimator": e, **{c: v.get(c, math.nan) for c in cols},
         "final_nees_95": _interval(v.get("final_nees_interval")), "wall_s": v["wall_s"]}
        for s, per in results.items() for e, v in per.items()
    ]  # fmt: skip


def _interval(bounds: list[float] | None) -> str:
    """A chi-square interval as a table cell (``-`` in results saved before it was measured)."""
    return "-" if bounds is None else f"[{bounds[0]:.2f}, {bounds[1]:.2f}]"


def figure(results: dict[str, dict[str, dict[str, Any]]]) -> Figure:
    """RMSE per estimator in each scenario, with the CRLB."""
    fig = Figure(figsize=(12, 4.5), layout="constrained")
    axes = fig.subplots(1, len(results))
    for ax, (scenario, per) in zip(np.atleast_1d(axes), results.items(), strict=True):
        names = list(per)
        ax.bar(range(len(names)), [per[n]["rmse_m"] for n in names], color="tab:blue")
        ax.axhline(per[names[0]]["crlb_rmse_m"], color="k", ls="--", label="CRLB")
        ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize="small")
        ax.set_yscale("log")
        ax.set_ylabel("RMSE of the correction (m)")
        ax.set_title(scenario)
        ax.legend(fontsize="small")
    return fig


def write(measured: dict[str, Any], out_dir: Path) -> None:
    """Write ``estimators.json``, ``estimators.md`` and ``estimators.png``."""
    results = measured["results"]
    with staged_files(out_dir) as stage:
        (stage / "estimators_run.json").write_text(result_json({k: v for k, v in measured.items() if k != "results"}))
        md = ["# Estimators against truth and the Cramér-Rao bound", "",
              f"`coopnav bench estimators`: {measured['seeds']} seeds per simulator scenario; converged means "
              f"{measured['converged_rule']}. Numbers in `estimators.json`.", "", "```",
              format_table(table_rows(results)).rstrip(), "```", "",
              "The thesis study's ranges are exact (the MATLAB model has no range noise); its bound is "
              "for the nominal 1 m sigma the estimators are told, so an estimator can beat it there. "
              "The simulator scenarios' DR error is a compass bias alone, so their bound is "
              "`coopnav.crlb.bias_only_bound`.", "",
              "Consistency (`coopnav.consistency`): `nees_mean` averages every estimate's NEES (2 if honest), "
              "`coverage_95` is the fraction of estimates inside their covariance's 95 % ellipse (0.95 if "
              "honest); `final_nees_mean` averages the runs' final estimates, which are independent, and "
              "`final_nees_95` is the chi-square 95 % interval an honest estimator's such mean lies in.",
              ""]  # fmt: skip
        stage_json_md(stage, "estimators", results, "\n".join(md))
        (stage / "estimators.png").write_bytes(figure_bytes(figure(results), "png"))


def rewrite(out_dir: Path) -> None:
    """Re-render the markdown and the plot from the saved numbers (no new measurement).

    Args:
        out_dir: The results directory holding ``estimators.json`` and ``estimators_run.json``.
    """
    details = json.loads((out_dir / "estimators_run.json").read_text())
    write({"results": json.loads((out_dir / "estimators.json").read_text()), **details}, out_dir)


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure and write; print the table.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options (default: a local process pool).

    Returns:
        0.
    """
    measured = measure(parallel=(options or BenchOptions()).parallel)
    write(measured, out_dir)
    print(format_table(table_rows(measured["results"])), end="")
    print(f"estimators: {measured['wall_s']:.0f} s; wrote {out_dir}/estimators.json")
    return 0

"""``coopnav bench ekf-noise``: the EKF with its range sigma adapted against the stated one, over seeds.

One seed of a log decides which placement an early window picks, so single runs
(the ``foreign`` bench's) cannot say whether the adapted range sigma
(:mod:`coopnav.estimators.ekf.adaptive`) helps. This bench flies each case over
many seeds twice, ``adapt_range_noise`` off and on, and reports per setting the
pooled RMSE, its 95th percentile, the mean and median final error, the NEES
mean (2 when honest) with the 95 % ellipse coverage, the ranges used and the
re-inflations, and the adapted sigma factor's median and range:

* ``noise-x10``: ``foreign``'s log whose ranges are ten times noisier (5 m) than
  stated (0.5 m), over :data:`FOREIGN_SEEDS` seeds;
* ``sim-correction`` and ``sim-correction-spurious``: the estimators bench's
  simulator scenarios, stated sigma right, over :data:`SIM_SEEDS` seeds.

Writes ``ekf_noise.json`` and ``ekf_noise.md``, all or nothing.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.estimator_cases import Case, sim_case, sim_scenario
from benchmarks.estimators_bench import PAIR, PRIOR, run_estimator
from benchmarks.foreign_bench import case as foreign_case
from benchmarks.options import BenchOptions
from benchmarks.published import publish_json_md
from coopnav import parallel
from coopnav.consistency import ellipse_coverage, nees
from coopnav.estimators import registry
from coopnav.estimators.ekf import EkfConfig, EkfEstimator
from coopnav.eval import ErrorStats, distances
from coopnav.io.tables import format_table

RESULT_STEM = "ekf_noise"
FOREIGN_SEEDS = 8
SIM_SEEDS = 30
CASES = ("noise-x10", "sim-correction", "sim-correction-spurious")
#: (case, seed, duration_s or None): one job, picklable for the executor.
Job = tuple[str, int, float | None]


def build(name: str, seed: int, duration_s: float | None) -> Case:
    """One case at one seed (``duration_s``: the simulator's, shortened for tests)."""
    if name == "noise-x10":
        return foreign_case(name, seed)
    return sim_case(sim_scenario(name.endswith("spurious")).with_overrides(duration_s=duration_s), seed, PRIOR)


def fly(job: Job) -> dict[bool, dict[str, Any]]:
    """Both settings on one case and seed: errors, NEES, counts and the factor per setting."""
    name, seed, duration_s = job
    c = build(name, seed, duration_s)
    base: EkfConfig = registry.spec("ekf").default_config(PAIR)
    out: dict[bool, dict[str, Any]] = {}
    for adapt in (False, True):
        est = EkfEstimator(dataclasses.replace(base, adapt_range_noise=adapt))
        estimates = run_estimator(est, c)
        errors = distances(np.array([e.offset for e in estimates]), c.truth)
        out[adapt] = {"errors": errors.tolist(), "nees": [nees(e, t) for e, t in zip(estimates, c.truth, strict=True)],
                      "used": est.accepted, "ranges": est.accepted + est.rejected, "reinflated": est.reinflated,
                      "factor": est.range_sigma_factor}  # fmt: skip
    return out


def summarise(runs: list[dict[bool, dict[str, Any]]]) -> dict[str, dict[str, float]]:
    """Per setting (``"stated"``, ``"adapted"``): the case's figures over its seeds."""
    out = {}
    for adapt, label in ((False, "stated"), (True, "adapted")):
        errs = np.concatenate([r[adapt]["errors"] for r in runs])
        final = np.array([r[adapt]["errors"][-1] for r in runs])
        n = np.concatenate([r[adapt]["nees"] for r in runs])
        factors = np.array([r[adapt]["factor"] for r in runs])
        out[label] = {
            "rmse_m": ErrorStats.of(errs).rmse, "p95_m": float(np.percentile(errs, 95)),
            "final_mean_m": float(final.mean()), "final_median_m": float(np.median(final)),
            "nees_mean": float(np.mean(n[np.isfinite(n)])), "coverage_95": ellipse_coverage(n),
            "used_fraction": sum(r[adapt]["used"] for r in runs) / max(sum(r[adapt]["ranges"] for r in runs), 1),
            "reinflated_mean": float(np.mean([r[adapt]["reinflated"] for r in runs])),
            "factor_median": float(np.median(factors)), "factor_min": float(factors.min()),
            "factor_max": float(factors.max()),
        }  # fmt: skip
    return out


def measure(
    parallel_config: parallel.ParallelConfig | None = None, seeds: dict[str, int] | None = None,
    duration_s: float | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Every case over its seeds (``seeds``: per case, default :data:`FOREIGN_SEEDS` / :data:`SIM_SEEDS`)."""
    started = time.perf_counter()
    counts = seeds or {n: FOREIGN_SEEDS if n == "noise-x10" else SIM_SEEDS for n in CASES}
    where = parallel_config or parallel.ParallelConfig()
    results = {}
    for name, k in counts.items():
        # The foreign log's seeds start at 1: its bench flies seed 7, one of them.
        first = 1 if name == "noise-x10" else 0
        results[name] = summarise(where.map(fly, [(name, s, duration_s) for s in range(first, first + k)]))
    return {"seeds": counts, "results": results, "wall_s": time.perf_counter() - started}


def table_rows(results: dict[str, Any]) -> list[dict[str, object]]:
    """One row per case and setting."""
    keys = ("rmse_m", "p95_m", "final_mean_m", "final_median_m", "nees_mean", "coverage_95", "used_fraction",
            "reinflated_mean", "factor_median", "factor_max")  # fmt: skip
    return [{"case": c, "sigma": label, **{k: row[label][k] for k in keys}}
            for c, row in results.items() for label in ("stated", "adapted")]  # fmt: skip


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure, write ``ekf_noise.json`` and ``ekf_noise.md``, print the table.

    Args:
        out_dir: The results directory.
        options: Where the seeds run (``--executor``, ``--workers``).

    Returns:
        0 (a comparison, no goal).
    """
    measured = measure((options or BenchOptions()).parallel)
    table = format_table(table_rows(measured["results"]))
    seeds = ", ".join(f"{k} {v}" for k, v in measured["seeds"].items())
    md = (f"# The EKF's range sigma: stated against adapted\n\nSee benchmarks/ekf_noise_bench.py. Seeds: {seeds}.\n\n"
          f"```\n{table}```\n")  # fmt: skip
    publish_json_md(out_dir, RESULT_STEM, measured, md, table)
    return 0

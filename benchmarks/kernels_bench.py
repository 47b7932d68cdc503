"""``coopnav bench kernels``: which robust kernel the factor graph should use by default.

Runs the batch factor graph with no kernel and with Huber, Cauchy and Tukey on
the estimator benchmark's simulator scenarios, with and without p = 0.4
spurious ranges of up to 20 m, and writes ``kernels.json`` and ``kernels.md``.
A good default keeps the spurious-free RMSE (it discards no good ranges) and
stays close to it with spurious ranges. The seeds run on ``coopnav bench``'s
``--executor``; each comes from its seed alone, so every executor gives the same numbers.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import estimators_bench
from benchmarks.estimator_cases import sim_case, sim_scenario
from benchmarks.options import BenchOptions
from benchmarks.published import publish_json_md
from coopnav.estimators import registry
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.parts import Kernel, RobustKernel
from coopnav.eval import ErrorStats, distances
from coopnav.io.tables import format_table
from coopnav.parallel import ParallelConfig

SEEDS = 20
#: Kernel widths in range sigmas: the usual 95 %-efficiency settings for Gaussian noise.
KERNELS: dict[str, tuple[Kernel, float]] = {
    "none": ("none", 1.0),
    "huber": ("huber", 1.345),
    "cauchy": ("cauchy", 2.3849),
    "tukey": ("tukey", 4.6851),
}


def seed_errors(job: estimators_bench.SimSeed) -> dict[str, list[float]]:
    """Every kernel's errors on one seed (module level, so a process pool or Ray can run it).

    Args:
        job: ``(spurious, seed, duration_s)`` as in :func:`benchmarks.estimators_bench.sim_seed`.

    Returns:
        Kernel -> error at each score time (m).
    """
    spurious, seed, duration_s = job
    case = sim_case(sim_scenario(spurious).with_overrides(duration_s=duration_s), seed, estimators_bench.PRIOR)
    out = {}
    for name, (robust, k) in KERNELS.items():
        est = registry.make_estimator("fg-batch", estimators_bench.PAIR, GraphConfig(robust=RobustKernel(robust, k)))
        offsets = np.array([e.offset for e in estimators_bench.run_estimator(est, case)])
        out[name] = distances(offsets, case.truth).tolist()
    return out


def measure(
    seeds: int = SEEDS, parallel: ParallelConfig | None = None, duration_s: float | None = None
) -> dict[str, Any]:
    """RMSE per kernel, with and without spurious ranges.

    Args:
        seeds: Seeds per scenario.
        parallel: Where the seeds run (default: a local process pool).
        duration_s: Shorten the simulator runs to this (s; tests).

    Returns:
        ``{scenario: {kernel: {"rmse_m", "p95_m"}}}`` plus timing.
    """
    started = time.perf_counter()
    results: dict[str, Any] = {}
    where = parallel or ParallelConfig()
    for name, spurious in (("sim-correction", False), ("sim-correction-spurious", True)):
        runs = where.map(seed_errors, [(spurious, s, duration_s) for s in range(seeds)])
        pooled = {k: np.concatenate([r[k] for r in runs]) for k in KERNELS}
        # p95 is not one of eval's fixed statistics: the tail is what separates the kernels.
        results[name] = {k: {"rmse_m": ErrorStats.of(e).rmse, "p95_m": float(np.percentile(e, 95.0))}
                         for k, e in pooled.items()}  # fmt: skip
    return {"results": results, "seeds": seeds, "wall_s": time.perf_counter() - started,
            "kernels": {k: {"robust": v[0], "k_sigmas": v[1]} for k, v in KERNELS.items()}}  # fmt: skip


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure and write ``kernels.json`` and ``kernels.md``.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options (default: a local process pool).

    Returns:
        0.
    """
    measured = measure(parallel=(options or BenchOptions()).parallel)
    rows = [{"scenario": s, "kernel": k, **v} for s, per in measured["results"].items() for k, v in per.items()]
    md = ["# Robust kernels for the factor graph's ranges", "",
          f"`coopnav bench kernels`: batch factor graph, {measured['seeds']} seeds per scenario.", "",
          "```", format_table(rows).rstrip(), "```", ""]  # fmt: skip
    publish_json_md(out_dir, "kernels", measured, "\n".join(md), format_table(rows))
    return 0

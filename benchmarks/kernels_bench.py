"""``coopnav bench kernels``: which robust kernel the factor graph should use by default.

Runs the batch factor graph with no kernel and with Huber, Cauchy and Tukey on
the estimator benchmark's simulator scenarios, with and without p = 0.4
spurious ranges of up to 20 m, and writes ``kernels.json`` and ``kernels.md``.
A good default keeps the spurious-free RMSE (it discards no good ranges) and
stays close to it with spurious ranges.
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import estimators_bench
from benchmarks.estimator_cases import sim_case, sim_scenario
from coopnav.estimators.factor_graph import FactorGraphConfig, FactorGraphEstimator
from coopnav.io.atomic import staged_directory
from coopnav.io.tables import format_table

SEEDS = 20
#: Kernel widths in range sigmas: the usual 95 %-efficiency settings for Gaussian noise.
KERNELS: dict[str, tuple[str, float]] = {
    "none": ("none", 1.0),
    "huber": ("huber", 1.345),
    "cauchy": ("cauchy", 2.3849),
    "tukey": ("tukey", 4.6851),
}


def _seed(args: tuple[bool, int]) -> dict[str, list[float]]:
    spurious, seed = args
    case = sim_case(sim_scenario(spurious), seed, estimators_bench.PRIOR)
    out = {}
    for name, (robust, k) in KERNELS.items():
        est = FactorGraphEstimator(FactorGraphConfig(mode="batch", robust=robust, robust_k=k))  # type: ignore[arg-type]
        for msg in case.stream:
            est.add(msg)
        err = np.array([est.estimate(float(t)).offset for t in case.times]) - case.truth
        out[name] = np.hypot(err[:, 0], err[:, 1]).tolist()
    return out


def measure(seeds: int = SEEDS) -> dict[str, Any]:
    """RMSE per kernel, with and without spurious ranges.

    Args:
        seeds: Seeds per scenario.

    Returns:
        ``{scenario: {kernel: {"rmse_m", "p95_m"}}}`` plus timing.
    """
    started = time.perf_counter()
    results: dict[str, Any] = {}
    with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for name, spurious in (("sim-correction", False), ("sim-correction-spurious", True)):
            runs = list(pool.map(_seed, [(spurious, s) for s in range(seeds)]))
            results[name] = {
                k: {"rmse_m": float(np.sqrt(np.mean(np.square(np.concatenate([r[k] for r in runs]))))),
                    "p95_m": float(np.percentile(np.concatenate([r[k] for r in runs]), 95.0))}
                for k in KERNELS
            }  # fmt: skip
    return {"results": results, "seeds": seeds, "wall_s": time.perf_counter() - started,
            "kernels": {k: {"robust": v[0], "k_sigmas": v[1]} for k, v in KERNELS.items()}}  # fmt: skip


def run(out_dir: Path) -> int:
    """Measure and write ``kernels.json`` and ``kernels.md``.

    Args:
        out_dir: The results directory.

    Returns:
        0.
    """
    measured = measure()
    rows = [{"scenario": s, "kernel": k, **v} for s, per in measured["results"].items() for k, v in per.items()]
    with staged_directory(out_dir) as stage:
        (stage / "kernels.json").write_text(json.dumps(measured, indent=2) + "\n")
        md = ["# Robust kernels for the factor graph's ranges", "",
              f"`coopnav bench kernels`: batch factor graph, {measured['seeds']} seeds per scenario.", "",
              "```", format_table(rows).rstrip(), "```", ""]  # fmt: skip
        (stage / "kernels.md").write_text("\n".join(md))
    print(format_table(rows), end="")
    return 0

"""``coopnav bench thesis-study``: the thesis's five study figures, reproduced.

Writes into the results directory, all or nothing:

* ``thesis_study.json``: every number, the settings, the verdicts and timing;
* ``thesis_study_<sweep>.csv`` and ``.png`` for Figs. 47, 49, 51 and 52;
* ``thesis_study_single_run.png`` (Figs. 54-56);
* ``thesis_study.md``: the summary, stating for each of the thesis's written
  conclusions whether the reproduction shows it.

Numbers are saved first and the plots drawn from the saved numbers.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.conclusions import Verdict, judge
from benchmarks.options import BenchOptions
from coopnav.correction import TestPointLayout
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_csv, format_table
from coopnav.parallel import ParallelConfig
from coopnav.plots.render import figure_bytes
from sim.study.config import StudyConfig
from sim.study.report import run_single, single_run_figure, single_run_summary, sweep_figure
from sim.study.sweeps import SINGLE_RUN_DEFAULTS, SWEEPS, run_sweep

_LOG = logging.getLogger(__name__)
PREFIX = "thesis_study"


def _config_dict(cfg: StudyConfig) -> dict[str, Any]:
    d = dataclasses.asdict(cfg)
    d["test_points"] = [list(p) for p in cfg.test_points.points]
    return d


def measure(base: StudyConfig | None = None, parallel: ParallelConfig | None = None) -> dict[str, Any]:
    """Run every experiment and judge the conclusions.

    Every sweep's values run on ``parallel``; the numbers are the same on every
    executor (each value has its own seeded generator, see
    :func:`~sim.study.sweeps.run_sweep`), only the wall times differ.

    Args:
        base: The study defaults (the thesis's, if not given).
        parallel: Where the swept values run (default: a local process pool).

    Returns:
        The JSON-ready results.
    """
    cfg0 = StudyConfig() if base is None else base
    sweeps: dict[str, Any] = {}
    started = time.perf_counter()
    for name, sweep in SWEEPS.items():
        cfg = dataclasses.replace(cfg0, **sweep.defaults)
        t0 = time.perf_counter()
        points = run_sweep(sweep, cfg, parallel=parallel or ParallelConfig())
        sweeps[name] = {
            "figure": sweep.figure, "x_label": sweep.x_label, "config": _config_dict(cfg),
            "wall_s": time.perf_counter() - t0, "points": points,
        }  # fmt: skip
        _LOG.info("%s: %d values in %.2f s", name, len(points), sweeps[name]["wall_s"])
    single_cfg = dataclasses.replace(cfg0, **SINGLE_RUN_DEFAULTS)
    single = single_run_summary(run_single(single_cfg))
    baseline = float(np.hypot(*np.subtract(*cfg0.test_points.horizontal[:2])))
    verdicts = judge({k: v["points"] for k, v in sweeps.items()}, single, baseline)
    return {
        "sweeps": sweeps,
        "single_run": {"config": _config_dict(single_cfg), "result": single},
        "conclusions": [dataclasses.asdict(v) for v in verdicts],
        "wall_s": time.perf_counter() - started,
        "environment": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "machine": platform.machine(),
        },
    }


def summary_markdown(results: dict[str, Any]) -> str:
    """The markdown summary of a results dictionary.

    Args:
        results: What :func:`measure` returned.

    Returns:
        Markdown text.
    """
    lines = [
        "# Thesis correction study, reproduced",
        "",
        "The MATLAB model of Appendix B (`sim/study/`), the thesis's defaults: LV 1.5 m/s, 1800 s of DR, "
        "the Fig. 46 layout (200 m baseline 200 m behind the LV), the automatic 49-combination compass-bias "
        "sweep. Produced by `coopnav bench thesis-study`; every number below is in `thesis_study.json`.",
        "",
        "## The thesis's conclusions",
        "",
        "| source | conclusion | measured | shown |",
        "|---|---|---|---|",
    ]
    for v in results["conclusions"]:
        lines.append(f"| {v['source']} | {v['claim']} | {v['measure']} | {'yes' if v['shown'] else 'NO'} |")
    single = results["single_run"]["result"]
    lines += [
        "",
        "## Single run (Figs. 53-56)",
        "",
        f"LV bias {single['lv_bias_deg']:g} deg, FV bias {single['fv_bias_deg']:g} deg, LV course "
        f"{single['heading_deg']:g} deg: relative error {single['pre_error_m']:.2f} m before, "
        f"{single['residual_m']:.2f} m after the correction.",
    ]
    for name, sweep in results["sweeps"].items():
        cols = (
            "x",
            "pre_error_mean_m",
            "residual_mean_m",
            "residual_p95_m",
            "residual_max_m",
            "n_runs",
        )
        rows = [{c: p[c] for c in cols} for p in sweep["points"]]
        lines += [
            "",
            f"## {name} ({sweep['figure']}): {sweep['x_label']}",
            "",
            "```",
            format_table(rows).rstrip(),
            "```",
        ]
    lines += ["", f"Total wall time {results['wall_s']:.1f} s ({results['environment']})."]
    return "\n".join(lines) + "\n"


def write(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """Write the numbers, then the plots drawn from them, then the summary.

    Args:
        results: What :func:`measure` returned.
        out_dir: The results directory.

    Returns:
        The files written.
    """
    names = [f"{PREFIX}.json", f"{PREFIX}.md", f"{PREFIX}_single_run.png"]
    with staged_files(out_dir) as stage:
        (stage / f"{PREFIX}.json").write_text(json.dumps(results, indent=2) + "\n")
        for name, sweep in results["sweeps"].items():
            stem = f"{PREFIX}_{name.replace('-', '_')}"
            (stage / f"{stem}.csv").write_text(format_csv(sweep["points"]))
            (stage / f"{stem}.png").write_bytes(figure_bytes(sweep_figure(SWEEPS[name], sweep["points"]), "png"))
            names += [f"{stem}.csv", f"{stem}.png"]
        single_cfg = StudyConfig(**_config_from_dict(results["single_run"]["config"]))
        (stage / f"{PREFIX}_single_run.png").write_bytes(figure_bytes(single_run_figure(run_single(single_cfg)), "png"))
        (stage / f"{PREFIX}.md").write_text(summary_markdown(results))
    return [out_dir / n for n in names]


def _config_from_dict(d: dict[str, Any]) -> dict[str, Any]:
    out = dict(d)
    out["test_points"] = TestPointLayout.from_pairs(d["test_points"])
    out["forced_error_m"] = tuple(d["forced_error_m"])
    return out


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure, write, and log the verdicts.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options (default: a local process pool).

    Returns:
        0 when every conclusion is shown, 1 otherwise.
    """
    results = measure(parallel=(options or BenchOptions()).parallel)
    files = write(results, out_dir)
    verdicts = [Verdict(**v) for v in results["conclusions"]]
    for v in verdicts:
        _LOG.log(
            logging.INFO if v.shown else logging.WARNING,
            "%s %s: %s",
            "shown" if v.shown else "NOT SHOWN",
            v.claim,
            v.measure,
        )
    shown = sum(v.shown for v in verdicts)
    print(f"thesis-study: {shown}/{len(verdicts)} conclusions shown; wrote {len(files)} files to {out_dir}")
    return 0 if all(v.shown for v in verdicts) else 1

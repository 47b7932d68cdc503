"""What ``coopnav study`` does (:mod:`sim.study.cli` defines its arguments): run a sweep or the single run."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from tqdm import tqdm

from coopnav import parallel
from coopnav.errors import ConfigError
from coopnav.io.atomic import atomic_write_bytes
from coopnav.io.tables import Format, render
from coopnav.plots.render import figure_bytes, figure_format
from sim.study.cli import SINGLE_RUN
from sim.study.config import StudyConfig
from sim.study.report import run_single, single_run_figure, single_run_summary, sweep_figure
from sim.study.sweeps import SINGLE_RUN_DEFAULTS, SWEEPS, run_sweep

_FIELDS = {
    "speed": "speed_mps", "heading_deg": "heading_deg", "lv_bias_deg": "lv_bias_deg",
    "fv_bias_deg": "fv_bias_deg", "dr_time": "dr_time_s", "transit_time": "transit_time_s",
    "delay": "delay_s", "p_spurious": "p_spurious", "max_spurious_m": "max_spurious_m",
    "iterations": "iterations", "tps": "test_points", "forced_error": "forced_error_m",
    "corrections": "corrections", "seed": "seed", "repeat_model": "repeat_model",
}  # fmt: skip


def _config(args: argparse.Namespace, defaults: dict[str, Any]) -> StudyConfig:
    # Options left out are absent from the namespace (SUPPRESS), so an explicit
    # "auto" (None) still overrides an experiment's default.
    given = vars(args)
    fields = dict(defaults) | {name: given[attr] for attr, name in _FIELDS.items() if attr in given}
    return StudyConfig(**fields)


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav study``.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    fmt: Format = args.format
    where = parallel.from_args(args)
    plot_fmt = "png" if args.plot is None else figure_format(args.plot)
    values: list[float] | None = getattr(args, "values", None)
    if args.sweep == SINGLE_RUN:
        if values is not None:
            raise ConfigError("--values applies to the sweeps, not to single-run")
        result = run_single(_config(args, dict(SINGLE_RUN_DEFAULTS)))
        sys.stdout.write(render(single_run_summary(result), fmt))
        if args.plot is not None:
            atomic_write_bytes(args.plot, figure_bytes(single_run_figure(result), plot_fmt))
        return 0
    sweep = SWEEPS[args.sweep]
    option = next((opt for opt, name in _FIELDS.items() if name == sweep.swept_field), None)
    if option is not None and option in vars(args):
        flag = "--" + option.replace("_", "-")
        raise ConfigError(f"{flag} is what the {sweep.name} sweep varies; give its values with --values")
    cfg = _config(args, dict(sweep.defaults))
    with tqdm(total=len(values or sweep.values), desc=sweep.name, disable=None, file=sys.stderr) as bar:
        points = run_sweep(sweep, cfg, values, lambda done, total: bar.update(1), where)
    sys.stdout.write(render(points, fmt))
    if args.plot is not None:
        atomic_write_bytes(args.plot, figure_bytes(sweep_figure(sweep, points), plot_fmt))
    return 0

"""What the study reports: the single run's numbers and every figure.

Shared by ``coopnav study`` and ``coopnav bench thesis-study`` so both print
and plot the same things.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coopnav.errors import ConfigError
from sim.study.config import StudyConfig
from sim.study.plots import plot_following, plot_run_tracks, plot_sweep
from sim.study.sweeps import StudyResult, Sweep, run_study
from sim.study.tracks import following_tracks, run_tracks


def run_single(cfg: StudyConfig) -> StudyResult:
    """Run the single-run experiment (Figs. 53-56).

    Args:
        cfg: A setting with both compass biases fixed and one iteration.

    Returns:
        The result (one run per round).

    Raises:
        ConfigError: If a bias is ``auto`` or iterations exceed 1.
    """
    if cfg.lv_bias_deg is None or cfg.fv_bias_deg is None or cfg.iterations != 1:
        raise ConfigError("single-run needs fixed --lv-bias-deg and --fv-bias-deg and --iterations 1")
    return run_study(cfg)


def single_run_summary(result: StudyResult) -> dict[str, Any]:
    """The single run's numbers, from its last correction (every round listed if several).

    Args:
        result: A single-run result.

    Returns:
        ``pre_error_m``, ``residual_m`` and the correction's details.
    """
    rows = []
    for k, rnd in enumerate(result.rounds, start=1):
        rows.append({
            "correction": k,
            "pre_error_m": float(rnd.pre_error_m[0]),
            "residual_m": float(rnd.residual_m[0]),
            "correction_north_m": float(rnd.correction[0, 0]),
            "correction_east_m": float(rnd.correction[0, 1]),
            "percent_reduction": float(rnd.percent_reduction[0]),
            "consistent": bool(rnd.consistent[0]),
        })  # fmt: skip
    out: dict[str, Any] = {
        "lv_bias_deg": float(result.lv_bias_deg[0]),
        "fv_bias_deg": float(result.fv_bias_deg[0]),
        "heading_deg": result.config.heading_deg,
    } | rows[-1]
    if len(rows) > 1:
        out["rounds"] = rows
    return out


def single_run_figure(result: StudyResult) -> Figure:
    """Figs. 54-56 of one run: the tracks, the procedure, and following afterwards.

    Args:
        result: A single-run result.

    Returns:
        The figure.
    """
    cfg, first = result.config, result.rounds[0]
    tracks = run_tracks(cfg, first)
    fig = Figure(figsize=(15, 5), layout="constrained")
    axes = fig.subplots(1, 3)
    plot_run_tracks(axes[0], tracks, "Tracks before and during the correction (Fig. 54)")
    axes[0].set_aspect("auto")  # a 3 km track 300 m wide is unreadable at equal scale
    plot_run_tracks(axes[1], tracks, "The procedure, ranges at the TPs (Fig. 55)")
    pts = np.vstack([tracks.lv_true_at_range, tracks.fv_true_at_range])
    pad = max(50.0, 0.2 * float(np.ptp(pts)))
    axes[1].set_xlim(pts[:, 1].min() - pad, pts[:, 1].max() + pad)
    axes[1].set_ylim(pts[:, 0].min() - pad, pts[:, 0].max() + pad)
    follow = following_tracks(
        cfg,
        result.rounds[-1],
        float(np.radians(result.lv_bias_deg[0])),
        float(np.radians(result.fv_bias_deg[0])),
    )
    plot_following(axes[2], follow, "Following 100 m behind after the correction (Fig. 56)")
    summary = single_run_summary(result)
    fig.suptitle(
        f"LV bias {summary['lv_bias_deg']:g} deg, FV bias {summary['fv_bias_deg']:g} deg, course "
        f"{cfg.heading_deg:g} deg: relative error {summary['pre_error_m']:.1f} m -> {summary['residual_m']:.1f} m"
    )
    return fig


def sweep_figure(sweep: Sweep, points: Sequence[dict[str, float]]) -> Figure:
    """One experiment's curves (Figs. 47, 49, 51, 52).

    Args:
        sweep: The experiment.
        points: Its summaries.

    Returns:
        The figure.
    """
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    plot_sweep(ax, points, sweep.x_label, f"{sweep.name} ({sweep.figure} of the thesis)")
    return fig

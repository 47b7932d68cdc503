"""Plots of the correction study. Each function draws on a given ``Axes``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sim.study.tracks import FollowingTracks, RunTracks

Axes = Any  # matplotlib.axes.Axes; matplotlib ships no stubs mypy --strict accepts


def plot_sweep(ax: Axes, points: Sequence[dict[str, float]], x_label: str, title: str) -> None:
    """Relative error before and after the correction against the swept value.

    Args:
        ax: Target axes.
        points: Sweep summaries (``x``, ``pre_error_mean_m``, ``residual_*``).
        x_label: Label of the swept value.
        title: Axes title.
    """
    x = np.array([p["x"] for p in points])
    ax.plot(x, [p["pre_error_mean_m"] for p in points], "k--", label="before correction (mean)")
    ax.plot(x, [p["residual_mean_m"] for p in points], "b-o", ms=3, label="after correction (mean)")
    ax.plot(x, [p["residual_p95_m"] for p in points], "b:", label="after correction (95th pct)")
    ax.plot(x, [p["residual_max_m"] for p in points], "r:", lw=0.8, label="after correction (max)")
    ax.set_xlabel(x_label)
    ax.set_ylabel("relative navigation error (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")


def plot_run_tracks(ax: Axes, tracks: RunTracks, title: str) -> None:
    """True and intended tracks of both vehicles, ranging positions marked (Figs. 54-55).

    Args:
        ax: Target axes.
        tracks: The run's polylines.
        title: Axes title.
    """
    # Charts put east on x and north on y.
    ax.plot(tracks.lv_intended[:, 1], tracks.lv_intended[:, 0], "b--", label="LV intended (reported)")
    ax.plot(tracks.lv_true[:, 1], tracks.lv_true[:, 0], "b-", label="LV true")
    ax.plot(tracks.fv_intended[:, 1], tracks.fv_intended[:, 0], "g--", label="FV intended (DR)")
    ax.plot(tracks.fv_true[:, 1], tracks.fv_true[:, 0], "g-", label="FV true")
    ax.plot(
        tracks.lv_true_at_range[:, 1],
        tracks.lv_true_at_range[:, 0],
        "bo",
        mfc="none",
        label="LV at range",
    )
    ax.plot(
        tracks.fv_true_at_range[:, 1],
        tracks.fv_true_at_range[:, 0],
        "go",
        mfc="none",
        label="FV at range",
    )
    for lv, fv in zip(tracks.lv_true_at_range, tracks.fv_true_at_range, strict=True):
        ax.plot([lv[1], fv[1]], [lv[0], fv[0]], "k:", lw=0.8)
    _chart(ax, title)


def plot_following(ax: Axes, tracks: FollowingTracks, title: str) -> None:
    """Track following after the correction, with and without it (Fig. 56).

    Args:
        ax: Target axes.
        tracks: The segments.
        title: Axes title.
    """
    ax.plot(tracks.lv_intended[:, 1], tracks.lv_intended[:, 0], "b--", label="LV intended")
    ax.plot(tracks.lv_true[:, 1], tracks.lv_true[:, 0], "b-", label="LV true")
    ax.plot(
        tracks.fv_true_uncorrected[:, 1],
        tracks.fv_true_uncorrected[:, 0],
        "r-",
        label="FV true, uncorrected",
    )
    ax.plot(
        tracks.fv_true_corrected[:, 1],
        tracks.fv_true_corrected[:, 0],
        "g-",
        label="FV true, corrected",
    )
    _chart(ax, title)


def _chart(ax: Axes, title: str) -> None:
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    ax.legend(fontsize="x-small")

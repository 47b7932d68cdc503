"""Plots of offline smoothing results: functions that draw on a given ``Axes``, and the figure of both."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from coopnav.pipeline.replay import LogResult


def correction_errors(ax: Axes, results: Sequence[LogResult]) -> None:
    """Error of each estimator's correction against truth over time (or the correction itself without truth).

    Args:
        ax: Where to draw.
        results: One result per estimator.
    """
    for r in results:
        if r.correction is not None:  # at the estimates the truth covers
            ax.plot(r.correction.t / 60.0, np.maximum(r.correction.errors, 1e-3), lw=0.8, label=r.estimator)
        else:  # the correction's size at each estimate (the LV's track has other times)
            t = np.array([e.t for e in r.estimates]) / 60.0
            c = np.array([(e.offset_north, e.offset_east) for e in r.estimates]).reshape(-1, 2)
            ax.plot(t, np.hypot(c[:, 0], c[:, 1]), lw=0.8, label=r.estimator)
    has_truth = any(r.correction is not None for r in results)
    ax.set_yscale("log" if has_truth else "linear")
    ax.set_xlabel("time (min)")
    ax.set_ylabel("correction error against truth (m)" if has_truth else "size of the correction (m)")
    ax.legend(fontsize="small")


def tracks(ax: Axes, results: Sequence[LogResult]) -> None:
    """The FV's DR and the LV's corrected track in the FV's DR frame, per estimator.

    Args:
        ax: Where to draw.
        results: One result per estimator (the FV's DR is drawn once).
    """
    if not results:
        return
    fv = results[0].fv_track
    ax.plot(fv.east, fv.north, "k.", ms=2, label="FV DR (the frame)")
    for r in results:
        ax.plot(r.lv_track.east, r.lv_track.north, lw=0.8, label=f"LV, {r.estimator}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.legend(fontsize="small")


def smooth_figure(results: Sequence[LogResult]) -> Figure:
    """The figure ``coopnav smooth`` writes: the correction errors beside the tracks.

    Args:
        results: One result per estimator.

    Returns:
        The figure (not attached to pyplot, so nothing needs closing).
    """
    fig = Figure(figsize=(13, 5), layout="constrained")
    left, right = fig.subplots(1, 2)
    correction_errors(left, results)
    tracks(right, results)
    return fig

"""Plots of offline smoothing results: functions that draw on a given ``Axes``, and the figure of both."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib import rcParams
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import LogFormatter

from coopnav.pipeline.replay import LogResult


def time_axis_label(t0: float) -> str:
    """The time axis's label: seconds from the log's start, naming the stamp ``t = 0`` is.

    Args:
        t0: The stamp of ``t = 0`` (s).

    Returns:
        The label.
    """
    return f"time from the log's start (s; t = 0 at stamp {t0:.3f} s)"


def start_of(results: Sequence[LogResult]) -> float:
    """The earliest time any result's tracks have (the FV's first DR sample), ``0.0`` for none.

    Args:
        results: Results of one log.

    Returns:
        The time (s).
    """
    return min((float(r.fv_track.t[0]) for r in results if len(r.fv_track)), default=0.0)


def correction_errors(ax: Axes, results: Sequence[LogResult], t0: float | None = None) -> None:
    """Error of each estimator's correction against truth over time (or the correction itself without truth).

    Time is seconds from ``t0``: a log's epoch stamps (~2e9 s) drawn as they are would
    leave matplotlib an offset ("+2.08e7") to read beside every tick.

    Args:
        ax: Where to draw.
        results: One result per estimator.
        t0: The stamp of ``t = 0`` (s; default :func:`start_of` the results: give the log's start).
    """
    t0 = start_of(results) if t0 is None else t0
    for r in results:
        if r.correction is not None:  # at the estimates the truth covers
            ax.plot(r.correction.t - t0, np.maximum(r.correction.errors, 1e-3), lw=0.8, label=r.estimator)
        else:  # the correction's size at each estimate (the LV's track has other times)
            t = np.array([e.t for e in r.estimates]) - t0
            c = np.array([(e.offset_north, e.offset_east) for e in r.estimates]).reshape(-1, 2)
            ax.plot(t, np.hypot(c[:, 0], c[:, 1]), lw=0.8, label=r.estimator)
    has_truth = any(r.correction is not None for r in results)
    ax.set_yscale("log" if has_truth else "linear")
    if has_truth:
        plain_log_labels(ax)
    ax.ticklabel_format(axis="x", style="plain", useOffset=False)
    ax.set_xlabel(time_axis_label(t0))
    ax.set_ylabel("correction error against truth (m)" if has_truth else "size of the correction (m)")
    ax.legend(fontsize="small")


def plain_log_labels(ax: Axes) -> None:
    """Label a log y axis in plain text ("4", "10", "1e-03"), not mathtext ("6 x 10^0" typeset).

    The same ticks, and the minor ones labelled when the axis spans few decades, as matplotlib's
    default does; plain text reads the same and spares a mathtext layout per label.

    Args:
        ax: An axes with a log y scale.
    """
    ax.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=False))
    # matplotlib's default thresholds: label the minor ticks when the axis spans under 2 decades
    ax.yaxis.set_minor_formatter(LogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.4)))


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


FIGSIZE_IN = (13.0, 5.0)
"""The smooth figure's size (inches): two panels side by side."""

DPI = 100
"""The resolution ``smooth.png`` is written at: 1300 x 500 pixels, the 10 pt text 14 pixels high."""

TICK_LABEL_CHARS = 7
"""The widest y tick label the margins leave room for: "-100000" (a DR frame within +-1000 km)."""


def _margins() -> dict[str, float]:
    """Margins (figure fractions) that fit the axis labels and tick labels at the current font size.

    Room on the left of each panel: a line of axis label, :data:`TICK_LABEL_CHARS` characters
    of tick label at 0.7 em each (a digit is 0.64 em in DejaVu Sans, matplotlib's default font,
    the minus sign wider), the ticks and their pads; below: two lines.
    """
    pt = float(rcParams["font.size"]) / 72.0  # one em (inches)
    width, height = FIGSIZE_IN
    left_in = pt * (1.6 + 0.7 * TICK_LABEL_CHARS + 1.0)  # label line, tick labels, ticks and pads
    bottom_in = pt * (2 * 1.6 + 1.0)
    edge_in = pt  # a clear em on the top and the right, for the last tick label's overhang
    panel_in = (width - 2 * left_in - edge_in) / 2.0  # two panels, each with a left margin
    return {"left": left_in / width, "right": 1.0 - edge_in / width, "bottom": bottom_in / height,
            "top": 1.0 - edge_in / height, "wspace": left_in / panel_in}  # fmt: skip


def smooth_figure(results: Sequence[LogResult], t0: float | None = None) -> Figure:
    """The figure ``coopnav smooth`` writes: the correction errors beside the tracks.

    Args:
        results: One result per estimator.
        t0: The stamp the time axis counts from (s; default :func:`start_of` the results).

    Returns:
        The figure (not attached to pyplot, so nothing needs closing).
    """
    fig = Figure(figsize=FIGSIZE_IN)
    # Fixed margins, not a layout engine: constrained layout draws the whole figure once more
    # (every tick and label) to measure it, about a third of the time to write smooth.png.
    fig.subplots_adjust(**_margins())
    left, right = fig.subplots(1, 2)
    correction_errors(left, results, t0)
    tracks(right, results)
    return fig

"""Tests for coopnav.plots.smooth: the lines drawn with and without ground truth, and the labels on the page."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

from coopnav.estimators.protocol import Pair
from coopnav.frames import FloatArray
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement
from coopnav.pipeline.replay import LogResult, replay_log
from coopnav.plots.smooth import TICK_LABEL_CHARS, correction_errors, smooth_figure, start_of, tracks

NAMES = ("closed-form", "fg-batch")


def stream(*, truth: bool) -> list[Message]:
    """Five minutes at 1 Hz: the LV east at 1.5 m/s with a (2, 1) m DR offset, the FV circling; exact ranges."""
    out: list[Message] = []
    w = 2.0 * math.pi / 300.0
    for t in range(301):
        lv = (0.0, 1.5 * t)
        fv = (lv[0] + 40.0 * (math.cos(w * t) - 1.0), lv[1] + 40.0 * math.sin(w * t))
        if truth:
            out += [GroundTruth(float(t), "lv", *lv, 10.0, 1.5708), GroundTruth(float(t), "fv", *fv, 20.0, 0.0)]
        out += [NavSample(float(t), "lv", lv[0] + 2.0, lv[1] + 1.0, 10.0, 1.5708, 1.5),
                NavSample(float(t), "fv", *fv, 20.0, 0.0, 1.5)]  # fmt: skip
        if t and t % 10 == 0:
            out.append(RangeMeasurement(float(t), "fv", "lv", math.hypot(fv[0] - lv[0], fv[1] - lv[1], 10.0), 0.1))
    return out


def xy(line: Line2D) -> tuple[FloatArray, FloatArray]:
    return np.asarray(line.get_xdata(), dtype=np.float64), np.asarray(line.get_ydata(), dtype=np.float64)


@pytest.fixture(scope="module")
def scored() -> list[LogResult]:
    records = stream(truth=True)
    return [replay_log(records, name, Pair()) for name in NAMES]


@pytest.fixture(scope="module")
def unscored() -> list[LogResult]:
    records = stream(truth=False)
    return [replay_log(records, name, Pair()) for name in NAMES]


def test_correction_errors_with_truth(scored: list[LogResult]) -> None:
    ax = Figure().subplots()
    correction_errors(ax, scored)
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == list(NAMES)
    for line, r in zip(lines, scored, strict=True):
        assert r.correction is not None
        assert r.correction.unscored == 0
        errors = r.correction.errors
        x, y = xy(line)
        np.testing.assert_allclose(x, np.array([e.t for e in r.estimates]) - start_of(scored))  # seconds
        np.testing.assert_allclose(y, np.maximum(errors, 1e-3))  # an exact 0 stays on a log axis
    assert float(np.min(xy(lines[0])[1])) == 1e-3  # the closed form is exact here
    assert ax.get_yscale() == "log"
    assert ax.get_ylabel() == "correction error against truth (m)"
    assert ax.get_legend() is not None


def test_correction_errors_without_truth_draw_the_correction(unscored: list[LogResult]) -> None:
    ax = Figure().subplots()
    correction_errors(ax, unscored)
    lines = ax.get_lines()
    assert len(lines) == len(NAMES)
    for line, r in zip(lines, unscored, strict=True):
        assert r.correction is None
        c = np.array([(e.offset_north, e.offset_east) for e in r.estimates])
        x, y = xy(line)
        assert len(x) == len(r.estimates)
        np.testing.assert_allclose(y, np.hypot(c[:, 0], c[:, 1]))
    assert float(xy(lines[0])[1][-1]) == pytest.approx(math.hypot(2.0, 1.0), abs=1e-9)
    assert ax.get_yscale() == "linear"
    assert ax.get_ylabel() == "size of the correction (m)"


@pytest.mark.parametrize("with_truth", [True, False])
def test_tracks_draw_the_frame_once_and_each_lv_track(
    with_truth: bool, scored: list[LogResult], unscored: list[LogResult]
) -> None:
    results = scored if with_truth else unscored
    ax = Figure().subplots()
    tracks(ax, results)
    frame, *lv_lines = ax.get_lines()
    assert frame.get_label() == "FV DR (the frame)"
    np.testing.assert_array_equal(xy(frame)[0], results[0].fv_track.east)
    np.testing.assert_array_equal(xy(frame)[1], results[0].fv_track.north)
    assert [line.get_label() for line in lv_lines] == [f"LV, {n}" for n in NAMES]
    for line, r in zip(lv_lines, results, strict=True):
        np.testing.assert_array_equal(xy(line)[0], r.lv_track.east)  # east across
        np.testing.assert_array_equal(xy(line)[1], r.lv_track.north)  # north up
    assert ax.get_aspect() == 1.0
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("east (m)", "north (m)")


def test_tracks_of_nothing_draw_nothing() -> None:
    ax = Figure().subplots()
    tracks(ax, [])
    assert ax.get_lines() == []


def test_both_panels_render(scored: list[LogResult], unscored: list[LogResult]) -> None:
    for results in (scored, unscored):
        fig = Figure()
        left, right = fig.subplots(1, 2)
        correction_errors(left, results)
        tracks(right, results)
        fig.canvas.draw()


def test_the_smooth_figure_has_the_two_panels(scored: list[LogResult]) -> None:
    fig = smooth_figure(scored)
    left, right = fig.axes
    assert left.get_yscale() == "log"
    assert (right.get_xlabel(), right.get_ylabel()) == ("east (m)", "north (m)")


def drawn(fig: Figure) -> None:
    FigureCanvasAgg(fig)  # attaches itself as fig.canvas
    fig.canvas.draw()


def drawn_texts(fig: Figure) -> list[Text]:
    """Every label the figure shows: the axis labels and the tick labels inside each axis's view."""
    out: list[Text] = []
    for ax in fig.axes:
        for axis, along in ((ax.xaxis, 0), (ax.yaxis, 1)):
            lo, hi = sorted(axis.get_view_interval())
            ticks = axis.get_ticklabels(which="both")
            out += [t for t in ticks if t.get_text() and lo <= t.get_position()[along] <= hi] + [axis.label]
    return out


def test_the_log_axis_is_labelled_in_plain_text(scored: list[LogResult]) -> None:
    fig = smooth_figure(scored)
    drawn(fig)
    left = fig.axes[0]
    assert left.get_yscale() == "log"
    labels = [t.get_text() for t in left.get_yticklabels(minor=True) + left.get_yticklabels() if t.get_text()]
    assert labels  # something to read the errors by
    assert not [s for s in labels if "$" in s]  # no mathtext


def test_the_widest_tick_labels_stay_inside_the_figure_and_off_the_other_panel(scored: list[LogResult]) -> None:
    fig = smooth_figure(scored)
    left, right = fig.axes
    widest = -(10 ** (TICK_LABEL_CHARS - 2))  # "-100000": the margins' design width
    right.set_aspect("auto")  # let the limits stand
    right.set_ylim(widest, -widest)
    right.set_yticks([widest, 0, -widest])
    drawn(fig)
    page = fig.bbox
    for text in drawn_texts(fig):
        box = text.get_window_extent()
        assert page.x0 <= box.x0, text
        assert box.x1 <= page.x1, text
        assert page.y0 <= box.y0, text
        assert box.y1 <= page.y1, text
    assert right.get_yticklabels()[0].get_text() == "\N{MINUS SIGN}100000"
    right_labels = [t.get_window_extent() for t in right.get_yticklabels()] + [right.yaxis.label.get_window_extent()]
    assert min(b.x0 for b in right_labels) > left.get_window_extent().x1  # off the left panel

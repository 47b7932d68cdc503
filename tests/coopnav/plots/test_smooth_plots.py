"""Tests for coopnav.plots.smooth: the lines drawn for results with and without ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from coopnav.estimators.protocol import Pair
from coopnav.frames import FloatArray
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement
from coopnav.pipeline.replay import LogResult, replay_log
from coopnav.plots.smooth import correction_errors, smooth_figure, start_of, tracks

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

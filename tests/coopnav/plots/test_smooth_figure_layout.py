"""coopnav.plots.smooth's figure: plain-text log labels, and fixed margins that keep every label on the page."""

from __future__ import annotations

import math

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

from coopnav.estimators.protocol import Pair
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement
from coopnav.pipeline.replay import LogResult, replay_log
from coopnav.plots.smooth import TICK_LABEL_CHARS, smooth_figure


def stream() -> list[Message]:
    """Ten minutes at 1 Hz, the LV east with a (2, 1) m DR offset, the FV on a circle; ranges every 10 s."""
    out: list[Message] = []
    w = 2.0 * math.pi / 600.0
    for t in range(601):
        lv = (0.0, 1.5 * t)
        fv = (lv[0] + 40.0 * (math.cos(w * t) - 1.0), lv[1] + 40.0 * math.sin(w * t))
        out += [GroundTruth(float(t), "lv", *lv, 10.0, 1.5708), GroundTruth(float(t), "fv", *fv, 20.0, 0.0)]
        out += [NavSample(float(t), "lv", lv[0] + 2.0, lv[1] + 1.0, 10.0, 1.5708, 1.5),
                NavSample(float(t), "fv", *fv, 20.0, 0.0, 1.5)]  # fmt: skip
        if t and t % 10 == 0:
            out.append(RangeMeasurement(float(t), "fv", "lv", math.hypot(fv[0] - lv[0], fv[1] - lv[1], 10.0), 0.5))
    return out


@pytest.fixture(scope="module")
def result() -> LogResult:
    return replay_log(stream(), "fg-batch", Pair())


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


def test_the_log_axis_is_labelled_in_plain_text(result: LogResult) -> None:
    fig = smooth_figure([result])
    drawn(fig)
    left = fig.axes[0]
    assert left.get_yscale() == "log"
    labels = [t.get_text() for t in left.get_yticklabels(minor=True) + left.get_yticklabels() if t.get_text()]
    assert labels  # something to read the errors by
    assert not [s for s in labels if "$" in s]  # no mathtext


def test_the_widest_tick_labels_stay_inside_the_figure_and_off_the_other_panel(result: LogResult) -> None:
    fig = smooth_figure([result])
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

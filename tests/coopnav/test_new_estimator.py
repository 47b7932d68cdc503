"""Adding an estimator is one class plus one registry entry: a toy runs every path by name alone.

The toy (``tests/coopnav/toy_estimator.py``) is registered here and never
named elsewhere: the log pipeline, the estimator benchmark's scoring and the
onboard controller (``tests/coopnav/test_onboard.py``) reach it through the
registry only.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from toy_estimator import BUILT, OFFSET, ToyConfig, build

from benchmarks.estimator_cases import Case
from benchmarks.estimators_bench import score
from coopnav.estimators import registry
from coopnav.estimators.protocol import Pair
from coopnav.estimators.registry import EstimatorSpec
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.pipeline.replay import replay_log

TIMES = np.arange(10.0, 61.0, 10.0)


@pytest.fixture
def toy() -> Iterator[None]:
    registry.register(EstimatorSpec("toy", "a constant correction", ToyConfig, build))
    BUILT.clear()
    yield
    registry.unregister("toy")


def stream() -> list[Message]:
    """A minute of two vehicles 50 m apart going east, a range every 10 s."""
    msgs: list[Message] = []
    for t in range(61):
        msgs += [NavSample(float(t), "lv", 0.0, 1.5 * t, 5.0, 1.5708, 1.5),
                 NavSample(float(t), "fv", -50.0, 1.5 * t, 5.0, 1.5708, 1.5)]  # fmt: skip
        if t in TIMES:
            msgs.append(RangeMeasurement(float(t), "fv", "lv", 50.0, 1.0))
    return msgs


def test_the_estimator_benchmark_scores_a_registered_toy(toy: None) -> None:
    truth = np.zeros((TIMES.size, 2))
    scores = score(Case(tuple(stream()), TIMES, truth, np.full((TIMES.size, 2, 2), np.nan)))
    assert list(scores) == list(registry.names())
    assert scores["toy"]["errors"] == pytest.approx([float(np.hypot(*OFFSET))] * TIMES.size, abs=1e-12)
    # Filtered: asked as the stream passes each score time, after it took every message before.
    assert BUILT[-1].asked == TIMES.tolist()


def test_the_log_pipeline_replays_a_registered_toy(toy: None) -> None:
    result = replay_log(stream(), "toy", Pair(fv="fv", lv="lv"))
    assert [e.t for e in result.estimates] == TIMES.tolist()
    assert {(e.offset_north, e.offset_east) for e in result.estimates} == {OFFSET}
    assert result.config == ToyConfig(pair=Pair(fv="fv", lv="lv"))
    # Filtered, so held from each range: the LV in the FV frame is its DR plus the offset from t = 10 s.
    assert result.lv_track.north[10] == pytest.approx(OFFSET[0], abs=1e-12)

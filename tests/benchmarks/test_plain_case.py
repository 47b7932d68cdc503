"""Tests for benchmarks.plain_case: the plain GTSAM script fed from a message stream, scored as estimators are."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from tolerances import LIBM_ULPS, float_tolerance

from benchmarks import plain_gtsam, speed_plain
from benchmarks.estimator_cases import Case
from benchmarks.plain_case import PAIR, plain_log, plain_score
from benchmarks.speed_logs import LogSpec, generate
from coopnav.estimators.graph import GraphConfig
from coopnav.messages import Message, NavSample, RangeMeasurement

#: Six minutes of the speed bench's synthetic log: 24 ranges.
HOURS = 0.1
#: A bag stamps in integer nanoseconds.
STAMP_S = 1e-9


@pytest.fixture(scope="module")
def stream() -> tuple[Message, ...]:
    return tuple(generate(LogSpec(hours=HOURS)).stream(truth=False))


def test_the_stream_gives_the_arrays_the_script_reads_from_its_bag(stream: tuple[Message, ...], tmp_path: Path) -> None:
    bag = tmp_path / "tiny.bag"
    speed_plain.write_bag(stream, bag)
    ours, theirs = plain_log(reversed(stream)), plain_gtsam.read_bag(bag)  # any order in: time order out
    assert ours.messages == sum(isinstance(m, NavSample | RangeMeasurement) for m in stream)
    assert set(ours.tracks) == set(theirs.tracks)
    for name, track in ours.tracks.items():
        other = theirs.tracks[name]
        np.testing.assert_allclose(track.t, other.t, rtol=0.0, atol=STAMP_S)
        scale = float(np.abs(np.concatenate([track.north, track.east])).max())
        np.testing.assert_allclose(track.north, other.north, rtol=0.0, atol=float_tolerance(scale, 1))
        # The bag holds the heading as a quaternion: a sine, a cosine, and atan2 back.
        turned = np.remainder(track.heading - other.heading + math.pi, math.tau) - math.pi
        assert np.abs(turned).max() <= float_tolerance(math.pi, 3 * LIBM_ULPS + 8)
    np.testing.assert_allclose(ours.range_t, theirs.range_t, rtol=0.0, atol=STAMP_S)
    assert (ours.range_src, ours.range_dst) == (theirs.range_src, theirs.range_dst)
    # The bag's range message holds a float32: rounded to half its epsilon, relative.
    np.testing.assert_allclose(ours.range_m, theirs.range_m, rtol=float(np.finfo(np.float32).eps) / 2.0, atol=0.0)


def test_the_score_is_the_scripts_correction_against_the_truth_held_past_its_last_node(
    stream: tuple[Message, ...],
) -> None:
    log = plain_log(stream)
    graph = plain_gtsam.build(log, speed_plain.plain_settings(GraphConfig(calibrate="off"), PAIR[1], PAIR))
    times, offsets, _ = plain_gtsam.corrections(graph, plain_gtsam.solve(graph.factors, graph.initial))
    after = times[-1] + 60.0  # a score time after the last range: the last node's correction
    truth = np.vstack([offsets + np.array([1.0, 0.0]), offsets[-1] + np.array([0.0, 2.0])])
    case = Case(stream, np.append(times, after), truth, np.full((times.size + 1, 2, 2), np.nan))
    got = plain_score(case)
    assert got["held"] == 1
    # The script is deterministic: the same graph solved again lands on the same values.
    np.testing.assert_allclose(got["errors"], [*[1.0] * times.size, 2.0], rtol=0.0, atol=float_tolerance(1e3, 8))
    assert got["final_error"] < got["initial_error"]
    assert all(n > 0.0 for n in got["nees"])


def test_a_score_time_before_any_range_node_is_refused(stream: tuple[Message, ...]) -> None:
    first = min(m.t for m in stream if isinstance(m, RangeMeasurement))
    case = Case(stream, np.array([first - 1.0]), np.zeros((1, 2)), np.full((1, 2, 2), np.nan))
    with pytest.raises(ValueError, match=r"no range node at or before t = "):
        plain_score(case)

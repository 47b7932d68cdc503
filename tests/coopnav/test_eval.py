"""coopnav.eval: one truth per log, one set of statistics, scored only where truth exists."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopnav.align import Se2
from coopnav.errors import TrajectoryError
from coopnav.eval import ErrorStats, Truth, distances, error_stats, score, score_aligned, score_position
from coopnav.messages import GroundTruth, Message, NavSample
from coopnav.trajectory import Trajectory


def test_error_stats_are_evo_s_set_plus_the_final_error() -> None:
    s = ErrorStats.of([3.0, 4.0, 0.0, 5.0])
    # rmse sqrt(50 / 4); mean 3; median 3.5; population std sqrt(((0)^2 + 1 + 9 + 4) / 4).
    assert s.rmse == pytest.approx(math.sqrt(12.5), rel=1e-15)
    assert (s.mean, s.median, s.min, s.max, s.final, s.n) == (3.0, 3.5, 0.0, 5.0, 5.0, 4)
    assert s.std == pytest.approx(math.sqrt(14.0 / 4.0), rel=1e-15)
    assert s.as_dict("track_", ("rmse", "max")) == {"track_rmse_m": s.rmse, "track_max_m": 5.0}
    assert list(s.as_dict()) == [f"{n}_m" for n in ErrorStats.NAMES]


def test_no_errors_have_no_statistics_not_nans() -> None:
    assert error_stats([]) is None
    with pytest.raises(TrajectoryError, match=r"errors have shape \(0,\); give a non-empty 1-D series"):
        ErrorStats.of([])


def test_distances_refuse_mismatched_shapes() -> None:
    np.testing.assert_array_equal(distances([[3.0, 4.0]], [[0.0, 0.0]]), [5.0])
    with pytest.raises(TrajectoryError, match=r"estimate \(1, 2\) and truth \(2, 2\) must both be \(n, 2\)"):
        distances([[3.0, 4.0]], [[0.0, 0.0], [1.0, 1.0]])


def _log() -> list[Message]:
    """Vehicle a: truth (t, 0) at t = 0..10 s, DR 1 m north of it; b: truth only until 5 s, at (0, -t)."""
    out: list[Message] = []
    for t in range(11):
        out.append(GroundTruth(float(t), "a", float(t), 0.0, 0.0, 0.0))
        out.append(NavSample(float(t), "a", float(t) + 1.0, 0.0, 0.0, 0.0, 1.0))
        if t <= 5:
            out.append(GroundTruth(float(t), "b", 0.0, -float(t), 0.0, 0.0))
        out.append(NavSample(float(t), "b", 0.0, -float(t), 0.0, 0.0, 1.0))
    return out


def test_truth_is_read_in_one_pass_and_a_repeated_time_keeps_the_later_record() -> None:
    log = [*_log(), GroundTruth(3.0, "a", 30.0, 0.0, 0.0, 0.0)]
    truth = Truth.from_records(log)
    assert set(truth.truth) == set(truth.dr) == {"a", "b"}
    assert len(truth.truth["a"]) == 11
    assert truth.truth["a"].north[3] == 30.0
    assert truth.truth["b"].t[-1] == 5.0


def test_position_is_scored_only_inside_the_truth_span_and_the_rest_counted() -> None:
    truth = Truth.from_records(_log())
    b = Trajectory("b", np.arange(11.0), np.full(11, 2.0), -np.arange(11.0), np.zeros(11))
    got = score_position(b, truth)
    assert got is not None
    assert got.stats is not None
    # Six samples (0-5 s) inside b's truth, each 2 m off; the five after are not scored as 2 m, nor held.
    assert (got.stats.n, got.unscored) == (6, 5)
    np.testing.assert_array_equal(got.t, np.arange(6.0))
    assert (got.stats.rmse, got.stats.max) == (2.0, 2.0)
    assert score_position(Trajectory("ghost", b.t, b.north, b.east, b.heading), truth) is None


def test_nothing_inside_the_span_gives_a_score_without_statistics() -> None:
    truth = Truth.from_records(_log())
    late = Trajectory("b", np.array([7.0, 8.0]), np.zeros(2), np.zeros(2), np.zeros(2))
    got = score_position(late, truth)
    assert got is not None
    assert got.stats is None
    assert got.unscored == 2


def test_relative_and_correction_need_every_track_they_use() -> None:
    truth = Truth.from_records(_log())
    times = np.array([2.5, 5.0, 6.0])
    rel = truth.relative("a", "b", times)
    assert rel is not None
    np.testing.assert_array_equal(rel.inside, [True, True, False])
    np.testing.assert_array_equal(rel.values, [[2.5, 2.5], [5.0, 5.0]])
    corr = truth.correction("a", "b", times)
    assert corr is not None
    # (a true - a DR) - (b true - b DR) = (-1, 0) - (0, 0), at the times both truths cover.
    np.testing.assert_array_equal(corr.values, [[-1.0, 0.0], [-1.0, 0.0]])
    got = score(times, [[-1.0, 0.0], [-1.0, 3.0], [9.0, 9.0]], corr)
    assert got is not None
    assert got.stats is not None
    np.testing.assert_array_equal(got.errors, [0.0, 3.0])
    assert got.unscored == 1
    assert truth.correction("a", "ghost", times) is None
    assert score(times, np.zeros((3, 2)), None) is None


def test_score_refuses_estimates_that_do_not_match_the_times() -> None:
    truth = Truth.from_records(_log())
    ref = truth.position("a", [1.0, 2.0])
    with pytest.raises(TrajectoryError, match=r"2 times, 3 estimates, 2 reference flags; give one of each"):
        score([1.0, 2.0], np.zeros((3, 2)), ref)


def test_alignment_removes_one_common_transform_fitted_inside_the_spans() -> None:
    truth = Truth.from_records(_log())
    shift = Se2(math.radians(10.0), 5.0, -2.0)
    tracks = {}
    for v in ("a", "b"):
        true = Trajectory("x", np.arange(11.0), np.arange(11.0) if v == "a" else np.zeros(11),
                          np.zeros(11) if v == "a" else -np.arange(11.0), np.zeros(11))  # fmt: skip
        moved = shift.apply(true.positions)
        tracks[v] = Trajectory(v, true.t, moved[:, 0], moved[:, 1], np.zeros(11))
    scores, fit = score_aligned(tracks, truth)
    assert fit is not None
    assert fit.theta == pytest.approx(-shift.theta, abs=1e-12)
    assert max(s.stats.max for s in scores.values() if s.stats is not None) < 1e-12
    # b's samples after its truth ends are neither scored nor part of the fit.
    assert (scores["b"].unscored, scores["a"].unscored) == (5, 0)
    assert score_aligned({}, truth) == ({}, None)

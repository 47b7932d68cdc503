"""coopnav.trajectory: frozen, validated arrays, and interpolation that matches DrTrack's to the bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopnav.errors import TrajectoryError
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.trajectory import Trajectory


def _track() -> Trajectory:
    t = np.array([0.0, 1.0, 3.0])
    return Trajectory("v", t, np.array([0.1, 0.7, 2.9]), np.array([-1.3, 0.2, 0.3]), np.array([3.1, -3.1, 0.0]))


def test_arrays_are_frozen_and_positions_stacked() -> None:
    tr = _track()
    with pytest.raises(ValueError, match="read-only"):
        tr.north[0] = 5.0
    np.testing.assert_array_equal(tr.positions, [[0.1, -1.3], [0.7, 0.2], [2.9, 0.3]])
    assert len(tr) == 3
    assert tr.covariance is None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"north": np.zeros(2)}, r"must be 1-D of one length"),
        ({"t": np.array([0.0, 2.0, 1.0])}, r"times must increase strictly; sort them and drop repeats"),
        ({"covariance": np.zeros((3, 3, 3))}, r"covariance has shape \(3, 3, 3\); give \(3, 2, 2\) or None"),
    ],
)
def test_bad_arrays_are_refused(kwargs: dict[str, np.ndarray], match: str) -> None:
    base = {"t": np.arange(3.0), "north": np.zeros(3), "east": np.zeros(3), "heading": np.zeros(3)}
    with pytest.raises(TrajectoryError, match=match):
        Trajectory("v", **(base | kwargs))


def test_from_rows_reads_both_layouts_and_refuses_others() -> None:
    tr = Trajectory.from_rows("v", [[0.0, 1.0, 2.0], [1.0, 3.0, 4.0]])
    np.testing.assert_array_equal(tr.heading, [0.0, 0.0])
    assert Trajectory.from_rows("v", [[0.0, 1.0, 2.0, 0.5]]).heading[0] == 0.5
    with pytest.raises(TrajectoryError, match=r"rows have shape \(1, 2\); give \(n, 3\) or \(n, 4\) rows"):
        Trajectory.from_rows("v", [[0.0, 1.0]])


def test_at_interpolates_exactly_as_drtrack_does() -> None:
    tr = _track()
    dr = DrTrack("v")
    for t, n, e, h in zip(tr.t, tr.north, tr.east, tr.heading, strict=True):
        dr.add(DrPose(float(t), float(n), float(e), float(h), 0.0, 0.0))
    times = np.array([0.0, 0.3, 1.0, 1.7, 2.9999, 3.0])
    got = tr.at(times)
    for i, t in enumerate(times):
        p = dr.at(float(t))
        assert (got.north[i], got.east[i]) == (p.north, p.east)  # bit for bit
    # Heading the short way round: 3.1 -> -3.1 rad crosses pi, not zero.
    assert abs(got.heading[1]) > 3.0
    assert got.heading[1] == pytest.approx(math.remainder(3.1 + 0.3 * (2.0 * math.pi - 6.2), 2.0 * math.pi))


def test_at_outside_the_span_is_refused_and_covers_says_where() -> None:
    tr = _track()
    np.testing.assert_array_equal(tr.covers([-0.1, 0.0, 3.0, 3.1]), [False, True, True, False])
    with pytest.raises(TrajectoryError, match=r"v: t=3.5 s is outside the track's span \[0, 3\] s; ask only where"):
        tr.at([1.0, 3.5])
    assert len(tr.at([])) == 0

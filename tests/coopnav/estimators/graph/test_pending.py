"""Tests for coopnav.estimators.graph.pending: ranges released once DR covers them, in time order."""

from __future__ import annotations

from coopnav.estimators.graph.pending import PendingRanges, range_state
from coopnav.estimators.inputs import VehicleTracks
from coopnav.messages import NavSample, RangeMeasurement

BEACONS = ("b0",)


def tracks_to(last: dict[str, float]) -> VehicleTracks:
    """Each vehicle's DR from t = 0 to its time in ``last``."""
    out = VehicleTracks()
    for name, end in last.items():
        for t in (0.0, end):
            out.add_nav(NavSample(t, name, t, 0.0, 0.0, 0.0, 1.0))
    return out


def test_a_range_waits_for_the_later_end_and_an_unseen_end_is_unknown() -> None:
    tracks = tracks_to({"a": 10.0, "b": 5.0})
    assert range_state(RangeMeasurement(5.0, "a", "b", 3.0, 0.1), tracks, BEACONS) == "ready"
    assert range_state(RangeMeasurement(6.0, "a", "b", 3.0, 0.1), tracks, BEACONS) == "wait"  # b's DR ends at 5 s
    assert range_state(RangeMeasurement(9.0, "a", "b0", 3.0, 0.1), tracks, BEACONS) == "ready"  # a beacon needs none
    assert range_state(RangeMeasurement(9.0, "a", "ghost", 3.0, 0.1), tracks, BEACONS) == "unknown"
    assert range_state(RangeMeasurement(6.0, "ghost", "b", 3.0, 0.1), tracks, BEACONS) == "wait"  # wait wins


def test_ready_releases_in_time_order_up_to_the_first_that_waits() -> None:
    queue = PendingRanges(BEACONS)
    late, early, blocked, ghost = (
        RangeMeasurement(4.0, "a", "b", 1.0, 0.1),
        RangeMeasurement(1.0, "a", "b0", 1.0, 0.1),
        RangeMeasurement(7.0, "a", "b", 1.0, 0.1),
        RangeMeasurement(2.0, "a", "ghost", 1.0, 0.1),
    )
    after = RangeMeasurement(8.0, "a", "b0", 1.0, 0.1)  # ready by itself, but behind one that waits
    for rng in (late, blocked, after, ghost, early):
        queue.push(rng)
    assert queue.ready(tracks_to({"a": 10.0, "b": 5.0})) == [early, late]
    assert len(queue) == 3  # the unknown end's range stays and blocks nothing; the waiting one holds the rest
    assert queue.ready(tracks_to({"a": 10.0, "b": 9.0, "ghost": 9.0})) == [ghost, blocked, after]
    assert len(queue) == 0

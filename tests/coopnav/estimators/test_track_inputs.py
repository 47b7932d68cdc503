"""Tests for coopnav.estimators.track (DrTrack) and coopnav.estimators.inputs (RelativeInputs, Pair).

Every pose and message is written out by hand, so each expected number can be
checked with a pencil.
"""

from __future__ import annotations

import logging
import math

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators.inputs import RelativeInputs, VehicleTracks
from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.messages import (
    CommsEvent,
    GroundTruth,
    Message,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
    StatusRequest,
    WaypointCommand,
)


def pose(t: float, north: float, east: float, heading: float = 0.0, speed: float = 1.0, depth: float = 5.0) -> DrPose:
    return DrPose(t, north, east, heading, speed, depth)


def track_of(*poses: DrPose) -> DrTrack:
    tr = DrTrack("fv")
    for p in poses:
        tr.add(p)
    return tr


# --- DrTrack --------------------------------------------------------------------------------------


def test_interpolation_is_linear_in_every_field() -> None:
    tr = track_of(pose(0.0, 0.0, 0.0, 0.0, 1.0, 5.0), pose(10.0, 10.0, 20.0, 0.5, 3.0, 7.0))
    p = tr.at(2.5)
    assert p.t == 2.5
    assert (p.north, p.east) == pytest.approx((2.5, 5.0), abs=1e-12)
    assert p.heading == pytest.approx(0.125, abs=1e-12)
    assert p.speed == pytest.approx(1.5, abs=1e-12)
    assert p.depth == pytest.approx(5.5, abs=1e-12)
    # At a sample time the sample itself.
    assert tr.at(10.0) == pose(10.0, 10.0, 20.0, 0.5, 3.0, 7.0)
    assert tr.at(0.0) == pose(0.0, 0.0, 0.0, 0.0, 1.0, 5.0)


def test_heading_interpolates_across_the_wrap() -> None:
    # 3.0 rad to -3.0 rad is a 0.283 rad turn through south, not 6 rad back through north.
    tr = track_of(pose(0.0, 0.0, 0.0, 3.0), pose(10.0, 0.0, 0.0, -3.0))
    mid = tr.at(5.0).heading
    assert abs(abs(mid) - math.pi) < 1e-12, mid
    quarter = tr.at(2.5).heading
    assert quarter == pytest.approx(3.0 + 0.25 * (2.0 * math.pi - 6.0), abs=1e-12)


def test_extrapolates_with_last_heading_and_speed() -> None:
    heading = math.radians(30.0)
    tr = track_of(pose(0.0, 0.0, 0.0), pose(10.0, 100.0, 50.0, heading, 2.0, 12.0))
    p = tr.at(25.0)
    assert p.t == 25.0
    assert p.north == pytest.approx(100.0 + 2.0 * 15.0 * math.cos(heading), abs=1e-12)
    assert p.east == pytest.approx(50.0 + 2.0 * 15.0 * math.sin(heading), abs=1e-12)
    assert (p.heading, p.speed, p.depth) == (heading, 2.0, 12.0)


def test_before_the_origin_returns_the_origin_unchanged() -> None:
    first = pose(5.0, 1.0, 2.0, 0.3, 1.0, 4.0)
    tr = track_of(first, pose(10.0, 5.0, 5.0))
    assert tr.at(-100.0) == first  # no DR before the origin: not even the time changes
    assert tr.origin == first


def test_empty_track() -> None:
    tr = DrTrack("lv")
    assert len(tr) == 0
    assert tr.last_t == -math.inf
    assert tr.poses == ()
    with pytest.raises(ValueError, match="lv: no DR samples yet"):
        tr.at(0.0)


def test_out_of_order_samples_are_sorted_counted_and_warned_once(caplog: pytest.LogCaptureFixture) -> None:
    tr = DrTrack("fv")
    with caplog.at_level(logging.WARNING, logger="coopnav.estimators.track"):
        for t in (0.0, 10.0, 20.0, 5.0, 15.0, 30.0, 1.0):
            tr.add(pose(t, t, 0.0))
    assert [p.t for p in tr.poses] == [0.0, 1.0, 5.0, 10.0, 15.0, 20.0, 30.0]
    assert tr.out_of_order == 3
    assert tr.duplicates == 0
    assert tr.last_t == 30.0
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    assert "t=5.000" in warnings[0].getMessage()
    assert "t=20.000" in warnings[0].getMessage()
    # The sorted-in samples are used: at(5) is the late sample, not an interpolation of 0 and 10.
    tr2 = track_of(pose(0.0, 0.0, 0.0), pose(10.0, 10.0, 0.0), pose(5.0, 0.0, 7.0))
    assert (tr2.at(5.0).north, tr2.at(5.0).east) == (0.0, 7.0)
    assert tr2.at(7.5).north == pytest.approx(5.0, abs=1e-12)


def test_duplicates_replace_and_are_counted(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="coopnav.estimators.track"):
        tr = track_of(pose(0.0, 0.0, 0.0), pose(10.0, 10.0, 0.0), pose(10.0, 20.0, 0.0), pose(0.0, 1.0, 0.0))
    assert len(tr) == 2
    assert tr.duplicates == 2
    assert tr.out_of_order == 0
    assert [p.north for p in tr.poses] == [1.0, 20.0]  # the newest copy wins
    assert not caplog.records  # a duplicate is not an out-of-order sample


def test_distance_between_sums_the_path() -> None:
    # (0, 0) -> (3, 4) -> (3, 10): legs of 5 m and 6 m.
    tr = track_of(pose(0.0, 0.0, 0.0), pose(10.0, 3.0, 4.0), pose(20.0, 3.0, 10.0, heading=0.0, speed=2.0))
    assert tr.distance_between(0.0, 20.0) == pytest.approx(11.0, abs=1e-12)
    assert tr.distance_between(0.0, 10.0) == pytest.approx(5.0, abs=1e-12)
    # From the middle of the first leg to the middle of the second: 2.5 + 3.
    assert tr.distance_between(5.0, 15.0) == pytest.approx(5.5, abs=1e-12)
    # Inside one leg: the straight chord.
    assert tr.distance_between(2.0, 6.0) == pytest.approx(2.0, abs=1e-12)
    # Past the last sample: dead-reckoned north at 2 m/s for 5 s adds 10 m.
    assert tr.distance_between(10.0, 25.0) == pytest.approx(6.0 + 10.0, abs=1e-12)
    assert tr.distance_between(15.0, 15.0) == 0.0
    assert tr.distance_between(15.0, 5.0) == 0.0
    # Not the net displacement: a there-and-back path counts both ways.
    back = track_of(pose(0.0, 0.0, 0.0), pose(10.0, 10.0, 0.0), pose(20.0, 0.0, 0.0, speed=0.0))
    assert back.distance_between(0.0, 20.0) == pytest.approx(20.0, abs=1e-12)


# --- Pair -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(("fv", "lv"), [("a", "a"), ("", "lv"), ("fv", "")])
def test_pair_needs_two_vehicles(fv: str, lv: str) -> None:
    with pytest.raises(ConfigError, match="name two different vehicles"):
        Pair(fv, lv)


# --- RelativeInputs -------------------------------------------------------------------------------


def nav(t: float, vehicle: str, north: float, east: float, depth: float = 10.0, heading: float = 0.0) -> NavSample:
    return NavSample(t, vehicle, north, east, depth, heading, 1.0)


def report(t: float, north: float, east: float, course: float = 0.0, speed: float = 1.5) -> StatusReport:
    return StatusReport(t, t + 2.0, "lv", north, east, 8.0, course, speed)


def test_status_reports_make_the_lv_track_without_nav() -> None:
    inputs = RelativeInputs(Pair())
    assert inputs.add(report(0.0, 0.0, 0.0, course=math.pi / 2)) is True
    assert inputs.add(report(30.0, 1.0, 45.0, course=math.pi / 2)) is True
    assert inputs.lv_source == "report"
    assert [(p.t, p.north, p.east, p.heading, p.speed, p.depth) for p in inputs.lv.poses] == [
        (0.0, 0.0, 0.0, math.pi / 2, 1.5, 8.0),
        (30.0, 1.0, 45.0, math.pi / 2, 1.5, 8.0),
    ]  # at the send time, with the reported course and speed
    # After the last report the FV dead-reckons the LV forward: 10 s east at 1.5 m/s.
    p = inputs.lv.at(40.0)
    assert (p.north, p.east) == pytest.approx((1.0, 60.0), abs=1e-12)
    assert not inputs.ignored


def test_lv_nav_samples_win_over_status_reports() -> None:
    inputs = RelativeInputs(Pair())
    inputs.add(nav(0.0, "lv", 0.0, 0.0))
    inputs.add(report(0.0, 99.0, 99.0))
    inputs.add(nav(10.0, "lv", 0.0, 10.0))
    inputs.add(report(10.0, 99.0, 99.0))
    assert inputs.lv_source == "nav"
    assert [(p.north, p.east) for p in inputs.lv.poses] == [(0.0, 0.0), (0.0, 10.0)]
    assert inputs.ignored == {"StatusReport (LV DR logged)": 2}


def test_lv_nav_replaces_an_earlier_report_track(caplog: pytest.LogCaptureFixture) -> None:
    """BUG: the first LV NavSample after status reports is lost.

    ``RelativeInputs.add`` picks ``track = self.lv`` before ``_lv_from("nav")`` replaces
    ``self.lv`` with a fresh track, so that sample goes into the discarded report track (where it
    also triggers a spurious out-of-order warning, t=5 after t=30) and the new track starts at
    the second sample: got ``[(6.0, 1.0, 3.0)]``.
    """
    inputs = RelativeInputs(Pair())
    inputs.add(report(0.0, 50.0, 50.0))
    inputs.add(report(30.0, 60.0, 60.0))
    with caplog.at_level(logging.INFO, logger="coopnav.estimators.inputs"):
        inputs.add(nav(5.0, "lv", 1.0, 2.0))
    inputs.add(nav(6.0, "lv", 1.0, 3.0))
    inputs.add(report(60.0, 70.0, 70.0))
    assert inputs.lv_source == "nav"
    # The first LV NavSample is the new track's origin: it must not be lost with the old track.
    assert [(p.t, p.north, p.east) for p in inputs.lv.poses] == [(5.0, 1.0, 2.0), (6.0, 1.0, 3.0)]
    assert inputs.ignored == {"StatusReport (LV DR logged)": 1}
    assert any("replacing the status-report track" in r.getMessage() for r in caplog.records)


def test_unrelated_messages_are_ignored_and_counted() -> None:
    inputs = RelativeInputs(Pair("auv1", "auv2"))
    unrelated: list[Message] = [
        nav(0.0, "auv3", 0.0, 0.0),
        NavSample(1.0, "fv", 0.0, 0.0, 0.0, 0.0, 0.0),  # the default names are not this pair
        StatusReport(0.0, 1.0, "auv1", 0.0, 0.0, 0.0, 0.0, 0.0),  # the FV's own report: not the LV's
        RangeMeasurement(0.0, "auv1", "beacon", 100.0, 1.0),
        RangeMeasurement(0.0, "auv3", "auv2", 100.0, 1.0),
        GroundTruth(0.0, "auv1", 0.0, 0.0, 0.0, 0.0),
        CommsEvent(0.0, "sent", "range", "auv1", "auv2"),
        WaypointCommand(0.0, "auv2", 0.0, 0.0, 1.0),
        StatusRequest(0.0, 1.0, "auv1", "auv2"),
        RelativeEstimate(0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 1.0)),
    ]
    assert [inputs.add(m) for m in unrelated] == [False] * len(unrelated)
    assert inputs.ignored == {
        "NavSample": 2, "StatusReport": 1, "RangeMeasurement": 2, "GroundTruth": 1, "CommsEvent": 1,
        "WaypointCommand": 1, "StatusRequest": 1, "RelativeEstimate": 1,
    }  # fmt: skip
    assert len(inputs.fv) == len(inputs.lv) == 0
    assert inputs.ranges == []
    assert inputs.lv_source is None


def test_ranges_in_either_direction_are_kept_in_arrival_order() -> None:
    inputs = RelativeInputs(Pair())
    a = RangeMeasurement(20.0, "fv", "lv", 100.0, 1.0)
    b = RangeMeasurement(10.0, "lv", "fv", 90.0, 2.0)
    assert inputs.add(a) is True
    assert inputs.add(b) is True
    assert inputs.ranges == [a, b]
    assert not inputs.ignored


def test_ready_needs_both_tracks_and_fv_dr_at_the_range_time() -> None:
    inputs = RelativeInputs(Pair())
    rng = RangeMeasurement(10.0, "fv", "lv", 100.0, 1.0)
    assert not inputs.ready(rng)
    inputs.add(nav(0.0, "fv", 0.0, 0.0))
    assert not inputs.ready(rng)  # no LV yet
    inputs.add(report(0.0, 0.0, 0.0))
    assert not inputs.ready(rng)  # the FV's DR stops at t=0
    inputs.add(nav(9.9, "fv", 0.0, 0.0))
    assert not inputs.ready(rng)
    inputs.add(nav(10.0, "fv", 0.0, 0.0))
    assert inputs.ready(rng)  # the LV may be extrapolated; the FV's own DR may not


def test_observation_projects_with_the_depth_difference() -> None:
    inputs = RelativeInputs(Pair())
    inputs.add(nav(0.0, "fv", 100.0, 0.0, depth=20.0))
    inputs.add(nav(10.0, "fv", 100.0, 20.0, depth=30.0))
    inputs.add(nav(0.0, "lv", 0.0, 0.0, depth=8.0))
    inputs.add(nav(10.0, "lv", 0.0, 10.0, depth=12.0))
    # At t=5: FV DR (100, 10) at 25 m, LV DR (0, 5) at 10 m: dz = 15 m.
    obs = inputs.observation(RangeMeasurement(5.0, "fv", "lv", 25.0, 0.7))
    assert obs.t == 5.0
    assert obs.dz_m == pytest.approx(15.0, abs=1e-12)
    assert obs.range_m == 25.0
    assert obs.horizontal_m == pytest.approx(20.0, abs=1e-12)  # the 15-20-25 triangle
    assert obs.sigma_m == 0.7
    assert obs.d == pytest.approx((100.0, 5.0), abs=1e-12)
    assert (obs.fv.north, obs.fv.east, obs.lv.north, obs.lv.east) == pytest.approx((100.0, 10.0, 0.0, 5.0))
    # Shorter than the depth difference: clamped to zero, not NaN.
    short = inputs.observation(RangeMeasurement(5.0, "fv", "lv", 10.0, 1.0))
    assert short.horizontal_m == 0.0
    # A shallower FV: dz is negative and |dz| is what projects.
    above = RelativeInputs(Pair())
    above.add(nav(0.0, "fv", 5.0, 0.0, depth=2.0))
    above.add(nav(0.0, "lv", 0.0, 0.0, depth=14.0))
    obs = above.observation(RangeMeasurement(0.0, "fv", "lv", 13.0, 1.0))
    assert obs.dz_m == -12.0
    assert obs.horizontal_m == pytest.approx(5.0, abs=1e-12)


def test_displacements_from_each_origin() -> None:
    inputs = RelativeInputs(Pair())
    inputs.add(nav(0.0, "lv", 10.0, 10.0))
    inputs.add(nav(10.0, "lv", 10.0, 30.0))
    inputs.add(nav(2.0, "fv", -5.0, 0.0))
    inputs.add(nav(12.0, "fv", 15.0, 0.0))
    lv, fv = inputs.displacements(7.0)
    assert lv == pytest.approx((0.0, 14.0), abs=1e-12)
    assert fv == pytest.approx((10.0, 0.0), abs=1e-12)


def test_vehicle_tracks_keep_reports_without_a_plan_until_own_dr_arrives() -> None:
    # A report with no waypoints is still a report: it must not pass for the vehicle's own DR.
    tracks = VehicleTracks()
    assert tracks.add_report(report(0.0, 0.0, 0.0)) is True
    assert tracks.add_report(report(30.0, 45.0, 0.0)) is True
    assert (len(tracks["lv"]), tracks.source("lv")) == (2, "report")
    tracks.add_nav(nav(31.0, "lv", 1.0, 2.0))
    assert (len(tracks["lv"]), tracks.source("lv")) == (1, "nav")
    assert tracks.add_report(report(60.0, 90.0, 0.0)) is False
    assert list(tracks) == ["lv"]

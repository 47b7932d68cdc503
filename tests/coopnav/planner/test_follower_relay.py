"""coopnav.planner.relay: what a convoy's follower reports to its own followers, and when."""

from __future__ import annotations

import math

import pytest
from tolerances import float_tolerance

from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, RelativeEstimate, StatusReport, StatusRequest
from coopnav.planner import FtlFollower, FtlFollowerConfig
from coopnav.planner.convoy import in_leader_frame
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.ftl_leader import LeaderPlan
from coopnav.planner.relay import FollowerRelay, RelayConfig, followers_plan

#: fv1's slotted plan: 15 m astern of the LV's (100, 0) on a northward leg, then of (100, 50) eastward.
SLOTTED = LeaderPlan((-15.0, 0.0), (85.0, 0.0), (100.0, 35.0), 1.5)
CFG = RelayConfig(tolerance_m=5.0, min_interval_s=10.0, refresh_s=30.0)
TOL = float_tolerance(100.0, 8)


def nav(t: float, north: float, east: float = 0.0) -> NavSample:
    return NavSample(t=t, vehicle="fv1", north=north, east=east, depth=10.0, heading=0.0, speed=1.5)


def test_the_plan_reported_is_the_commanded_waypoint_then_the_slot() -> None:
    # Steering to its carrot (70, 0) 30 m astern: the slot's waypoint (85, 0) comes after it.
    plan = followers_plan((10.0, 0.0), (70.0, 0.0), 1.8, SLOTTED, 5.0)
    assert (plan.previous_wp, plan.current_wp, plan.next_wp, plan.speed) == ((10.0, 0.0), (70.0, 0.0),
                                                                            (85.0, 0.0), 1.8)  # fmt: skip
    # Steering within the tolerance of the slot's waypoint: the slot's next one comes after it.
    near = followers_plan((10.0, 0.0), (82.0, 0.0), 1.5, SLOTTED, 5.0)
    assert near.next_wp == (100.0, 35.0)


def test_on_its_way_to_the_end_of_its_track_it_reports_that_end_and_the_next() -> None:
    # Steering to its carrot (70, 0) on the way to the track's end (100, 0), then east to (100, 50).
    track = ((100.0, 0.0), (100.0, 50.0))
    plan = followers_plan((10.0, 0.0), (70.0, 0.0), 1.8, SLOTTED, 5.0, track)
    assert (plan.previous_wp, plan.current_wp, plan.next_wp, plan.speed) == ((10.0, 0.0), (100.0, 0.0),
                                                                            (100.0, 50.0), 1.8)  # fmt: skip
    # 4 m off the line to the end is on its way; 6 m off (a waypoint the safety rules moved) is not.
    assert followers_plan((10.0, 0.0), (70.0, 4.0), 1.8, SLOTTED, 5.0, track).current_wp == (100.0, 0.0)
    aside = followers_plan((10.0, 0.0), (70.0, 6.0), 1.8, SLOTTED, 5.0, track)
    assert (aside.current_wp, aside.next_wp) == ((70.0, 6.0), (85.0, 0.0))
    # Past the end by less than the tolerance is at it; by more is beyond its turn, no way to it.
    assert followers_plan((10.0, 0.0), (104.0, 0.0), 1.8, SLOTTED, 5.0, track).current_wp == (100.0, 0.0)
    assert followers_plan((10.0, 0.0), (106.0, 0.0), 1.8, SLOTTED, 5.0, track).current_wp == (106.0, 0.0)


def test_waypoints_moved_within_the_tolerance_are_told_as_before() -> None:
    # A new correction moves the track's end 3 m: its followers keep the plan they complete.
    relay = FollowerRelay("fv1", ("fv2",), CFG)
    relay.step(0.0, nav(0.0, 0.0), LeaderPlan((0.0, 0.0), (90.0, 0.0), (90.0, 60.0), 1.5), [])
    moved = LeaderPlan((45.0, 3.0), (90.0, 3.0), (92.0, 62.0), 1.5)
    told = relay.step(30.0, nav(30.0, 45.0, 3.0), moved, []).reports  # the refresh
    assert [(r.current_wp, r.next_wp) for _, r in told] == [((90.0, 0.0), (90.0, 60.0))]
    # Past the end, the next one told stays as told when it comes up as the current one.
    on = LeaderPlan((90.0, 10.0), (91.0, 61.0), None, 1.5)
    told = relay.step(60.0, nav(60.0, 90.0, 10.0), on, []).reports
    assert [(r.current_wp, r.next_wp) for _, r in told] == [((90.0, 60.0), None)]
    # Moved by more than the tolerance: told as it is.
    far = LeaderPlan((90.0, 20.0), (97.0, 60.0), None, 1.5)
    told = relay.step(90.0, nav(90.0, 90.0, 20.0), far, []).reports
    assert [r.current_wp for _, r in told] == [(97.0, 60.0)]


def test_a_relay_tells_at_the_start_and_again_only_when_the_prediction_is_off() -> None:
    relay = FollowerRelay("fv1", ("fv2",), CFG)
    first = relay.step(0.0, nav(0.0, 0.0), LeaderPlan((0.0, 0.0), (90.0, 0.0), None, 1.5), [])
    assert [dst for dst, _ in first.reports] == ["fv2"]
    report = first.reports[0][1]
    assert (report.current_wp, report.speed) == ((90.0, 0.0), 1.5)
    assert report.course == pytest.approx(0.0, abs=TOL)
    # 20 s on at the reported 1.5 m/s it is where fv2 predicts it (30 m north): nothing to tell.
    assert relay.step(20.0, nav(20.0, 30.0), LeaderPlan((30.0, 0.0), (90.0, 0.0), None, 1.5), []).reports == ()
    # 4 m short of the prediction is within the 5 m tolerance; 6 m short is not.
    assert relay.step(22.0, nav(22.0, 29.0), LeaderPlan((29.0, 0.0), (90.0, 0.0), None, 1.4), []).reports == ()
    told = relay.step(24.0, nav(24.0, 30.0), LeaderPlan((30.0, 0.0), (90.0, 0.0), None, 1.2), []).reports
    assert [(dst, r.north, r.speed) for dst, r in told] == [("fv2", 30.0, 1.2)]
    assert relay.logic.unasked == 2


def test_a_moved_waypoint_is_told_but_not_sooner_than_the_least_interval() -> None:
    relay = FollowerRelay("fv1", ("fv2",), CFG)
    relay.step(0.0, nav(0.0, 0.0), LeaderPlan((0.0, 0.0), (90.0, 0.0), None, 1.5), [])
    moved = LeaderPlan((7.5, 0.0), (90.0, 20.0), None, 1.5)
    assert relay.step(5.0, nav(5.0, 7.5), moved, []).reports == ()  # 5 s < 10 s since the last
    assert [r.current_wp for _, r in relay.step(10.0, nav(10.0, 15.0), moved, []).reports] == [(90.0, 20.0)]
    # A next waypoint appearing is a change too.
    with_next = LeaderPlan((30.0, 0.0), (90.0, 20.0), (90.0, 80.0), 1.5)
    assert [r.next_wp for _, r in relay.step(20.0, nav(20.0, 30.0, 0.0), with_next, []).reports] == [(90.0, 80.0)]


def test_an_unchanged_plan_is_told_again_after_the_refresh() -> None:
    relay = FollowerRelay("fv1", ("fv2",), CFG)
    plan = LeaderPlan((0.0, 0.0), (0.0, 0.0), None, 0.0)  # holding where it is: a prediction that stays right
    assert len(relay.step(0.0, nav(0.0, 0.0), plan, []).reports) == 1
    assert relay.step(29.0, nav(29.0, 0.0), plan, []).reports == ()
    assert len(relay.step(30.0, nav(30.0, 0.0), plan, []).reports) == 1


def test_a_report_that_may_have_been_lost_is_made_good_at_the_next_chance() -> None:
    relay = FollowerRelay("fv1", ("fv2",), CFG)
    ahead = (90.0, 0.0)
    relay.step(0.0, nav(0.0, 0.0), LeaderPlan((0.0, 0.0), ahead, None, 2.0), [])  # told: 2 m/s
    # It slowed to 1 m/s at t = 2 s: at 12 s it is 7 m short of the prediction, and tells it.
    (told,) = relay.step(12.0, nav(12.0, 17.0), LeaderPlan((17.0, 0.0), ahead, None, 1.0), []).reports
    assert (told[1].north, told[1].speed) == (17.0, 1.0)
    # Nothing acknowledges it. 10 s on, fv2 is right if it got it (27 m), 17 m off if it lost it
    # and still flies the first report (44 m): told again now, not at the 30 s refresh.
    again = relay.step(22.0, nav(22.0, 27.0), LeaderPlan((27.0, 0.0), ahead, None, 1.0), []).reports
    assert [(dst, r.north) for dst, r in again] == [("fv2", 27.0)]
    # Both reports it may hold now predict it right: nothing more to tell.
    assert relay.step(32.0, nav(32.0, 37.0), LeaderPlan((37.0, 0.0), ahead, None, 1.0), []).reports == ()
    assert relay.logic.unasked == 3


def test_a_request_is_answered_whenever_it_comes() -> None:
    relay = FollowerRelay("fv1", ("fv2",), CFG)
    plan = LeaderPlan((0.0, 0.0), (0.0, 0.0), None, 0.0)
    relay.step(0.0, nav(0.0, 0.0), plan, [])
    ask = StatusRequest(t_sent=2.0, t_received=3.0, src="fv2", dst="fv1")
    assert [dst for dst, _ in relay.step(3.0, nav(3.0, 0.0), plan, [ask]).reports] == ["fv2"]
    assert (relay.logic.answered, relay.logic.unasked) == (1, 1)
    with pytest.raises(MessageError, match=r"^NavSample.vehicle='lv' is not this leader 'fv1'"):
        relay.step(4.0, NavSample(4.0, "lv", 0.0, 0.0, 5.0, 0.0, 1.5), plan, [])


def test_a_plan_for_neighbours_is_moved_into_the_leaders_frame() -> None:
    correction = RelativeEstimate(9.0, 3.0, -2.0, (1.0, 0.0, 0.0, 1.0))
    plan = LeaderPlan((10.0, 0.0), (70.0, 0.0), (85.0, 0.0), 1.8)
    moved_nav, moved = in_leader_frame(nav(1.0, 10.0), plan, correction)
    assert (moved_nav.north, moved_nav.east) == pytest.approx((7.0, 2.0), abs=TOL)
    assert moved.current_wp == pytest.approx((67.0, 2.0), abs=TOL)
    assert moved.next_wp == pytest.approx((82.0, 2.0), abs=TOL)
    assert moved.speed == 1.8
    assert in_leader_frame(nav(1.0, 10.0), plan, None) == (nav(1.0, 10.0), plan)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tolerance_m": 0.0}, r"^tolerance_m=0(\.0)? m must be > 0"),
        ({"min_interval_s": -1.0}, r"^min_interval_s=-1\.0 s must be >= 0"),
        ({"min_interval_s": 40.0}, r"^min_interval_s=40\.0 s exceeds refresh_s=30\.0 s"),
        ({"refresh_s": math.inf}, r"^refresh_s=inf"),
    ],
)
def test_a_bad_relay_config_is_one_line(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        RelayConfig(**kwargs)


def test_a_follower_tells_the_end_of_the_track_it_flies_and_the_waypoint_after() -> None:
    fv = FtlFollower("fv1", "lv")
    report = StatusReport(t_sent=0.0, t_received=0.0, vehicle="lv", north=50.0, east=0.0, depth=5.0, course=0.0,
                          speed=1.5, current_wp=(200.0, 0.0), next_wp=(200.0, 60.0))  # fmt: skip
    correction = RelativeEstimate(0.0, 2.0, -1.0, (1.0, 0.0, 0.0, 1.0))
    assert fv.track is None
    action = fv.step(0.0, nav(0.0, 0.0), report, correction)
    assert action.state == "follow"
    assert fv.track == ((202.0, -1.0), (202.0, 59.0))  # the LV's waypoints, corrected
    # In a formation, the ends of its track moved abeam: 25 m to starboard of the northward leg,
    # then of the eastward one (no turn after it known).
    abeam = FtlFollower("fv1", "lv", FtlFollowerConfig(ftl=FtlConfig(starboard_m=25.0)))
    abeam.step(0.0, nav(0.0, 0.0), report, None)
    assert abeam.track is not None
    end, after = abeam.track
    assert end == pytest.approx((175.0, 25.0), abs=TOL)  # the mitre of the right turn
    assert after == pytest.approx((175.0, 60.0), abs=TOL)

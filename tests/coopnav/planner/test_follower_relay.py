"""coopnav.planner.relay: what a convoy's follower reports to its own followers, and when."""

from __future__ import annotations

import math

import pytest
from tolerances import float_tolerance

from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, RelativeEstimate, StatusRequest
from coopnav.planner.convoy import in_leader_frame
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

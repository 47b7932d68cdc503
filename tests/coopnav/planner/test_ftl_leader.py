"""Tests for coopnav.planner.ftl_leader: the LV's FTL logic (Fig. 60)."""

from __future__ import annotations

import math

import pytest

from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, StatusRequest
from coopnav.planner.ftl_leader import FtlLeader, LeaderPlan

PLAN = LeaderPlan(previous_wp=(0.0, 0.0), current_wp=(0.0, 100.0), next_wp=(20.0, 100.0), speed=1.5)
TURNED = LeaderPlan(previous_wp=(0.0, 100.0), current_wp=(20.0, 100.0), next_wp=(20.0, 0.0), speed=1.5)


def nav(t: float, heading: float = 0.3) -> NavSample:
    return NavSample(t=t, vehicle="lv", north=1.0, east=50.0, depth=5.0, heading=heading, speed=1.5)


def ask(t: float, src: str = "fv", dst: str = "lv") -> StatusRequest:
    return StatusRequest(t_sent=t - 1.0, t_received=t, src=src, dst=dst)


def started(followers: tuple[str, ...] = ("fv",), *, on_change: bool = True) -> FtlLeader:
    """A leader past its first step (the mission's start, itself a waypoint change)."""
    lv = FtlLeader("lv", followers, report_on_waypoint_change=on_change)
    act = lv.step(0.0, nav(0.0), PLAN, [])
    assert [dst for dst, _ in act.reports] == (list(followers) if on_change else [])
    return lv


def test_the_mission_start_tells_every_follower() -> None:
    lv = FtlLeader("lv", ["fv", "fv2"])
    act = lv.step(0.0, nav(0.0), PLAN, [ask(0.0)])
    assert [dst for dst, _ in act.reports] == ["fv", "fv2"]  # fv's request folded into its report
    assert all(r.current_wp == (0.0, 100.0) for _, r in act.reports)
    assert (lv.answered, lv.unasked) == (0, 2)


def test_answers_requests_with_its_dr_state_and_plan() -> None:
    lv = started()
    lv.unasked = 0
    act = lv.step(10.0, nav(10.0), PLAN, [ask(10.0)])
    assert act.state == "transit"
    ((dst, rep),) = act.reports
    assert dst == "fv"
    assert (rep.t_sent, rep.t_received, rep.vehicle, rep.north, rep.east, rep.depth) == (
        10.0,
        10.0,
        "lv",
        1.0,
        50.0,
        5.0,
    )
    assert rep.course == pytest.approx(math.pi / 2, abs=1e-12)  # the leg's course, not the heading
    assert (rep.speed, rep.current_wp, rep.next_wp) == (1.5, (0.0, 100.0), (20.0, 100.0))
    assert (lv.answered, lv.unasked) == (1, 0)


def test_ignores_requests_for_another_vehicle_and_stays_quiet_without_events() -> None:
    lv = started()
    assert lv.step(1.0, nav(1.0), PLAN, [ask(1.0, dst="auv3")]).reports == ()
    assert lv.step(2.0, nav(2.0), PLAN, []).reports == ()  # same waypoint: nothing to say
    assert (lv.answered, lv.unasked) == (0, 1)


def test_unasked_report_to_every_follower_on_a_waypoint_change() -> None:
    lv = started(("fv", "fv2"))
    act = lv.step(1.0, nav(1.0), TURNED, [])
    assert [dst for dst, _ in act.reports] == ["fv", "fv2"]
    assert all(r.current_wp == (20.0, 100.0) and r.next_wp == (20.0, 0.0) for _, r in act.reports)
    assert all(r.course == pytest.approx(0.0, abs=1e-12) for _, r in act.reports)
    assert (lv.answered, lv.unasked) == (0, 4)
    assert lv.step(2.0, nav(2.0), TURNED, []).reports == ()


def test_a_request_in_the_step_of_a_change_is_answered_once() -> None:
    lv = started()
    act = lv.step(1.0, nav(1.0), TURNED, [ask(1.0), ask(1.0, src="auv3")])
    # auv3 is no follower: answered; fv is told by the unasked report only.
    assert [dst for dst, _ in act.reports] == ["auv3", "fv"]
    assert (lv.answered, lv.unasked) == (1, 2)


def test_duplicate_requests_in_one_step_are_answered_once() -> None:
    lv = started()
    act = lv.step(1.0, nav(1.0), PLAN, [ask(1.0), ask(1.0)])
    assert len(act.reports) == 1
    assert lv.answered == 1


def test_off_switch_reports_only_when_asked() -> None:
    lv = started(on_change=False)
    assert lv.step(1.0, nav(1.0), TURNED, []).reports == ()
    act = lv.step(2.0, nav(2.0), TURNED, [ask(2.0)])
    assert [dst for dst, _ in act.reports] == ["fv"]
    assert (lv.answered, lv.unasked) == (1, 0)


def test_done_reports_speed_zero_and_no_waypoint() -> None:
    lv = started()
    done = LeaderPlan(previous_wp=(20.0, 0.0), current_wp=None, next_wp=None, speed=1.5)
    act = lv.step(5.0, nav(5.0, heading=-0.4), done, [ask(5.0)])
    assert (act.state, lv.state) == ("done", "done")
    ((dst, rep),) = act.reports  # the change to "no waypoint" is an unasked report; the request is folded in
    assert (dst, rep.speed, rep.current_wp, rep.next_wp, rep.course) == ("fv", 0.0, None, None, -0.4)
    assert (lv.answered, lv.unasked) == (0, 2)


@pytest.mark.parametrize(
    ("plan", "course"),
    [
        (LeaderPlan((0.0, 0.0), (0.0, 100.0), None, 1.0), math.pi / 2),
        (LeaderPlan((0.0, 0.0), (-10.0, -10.0), None, 1.0), -3.0 * math.pi / 4),
        (LeaderPlan((5.0, 5.0), (5.0, 5.0), None, 1.0), 0.3),  # a zero-length leg: the heading
        (LeaderPlan(None, (5.0, 5.0), None, 1.0), 0.3),  # no start point yet: the heading
    ],
)
def test_course_of_the_leg(plan: LeaderPlan, course: float) -> None:
    assert plan.course(0.3) == pytest.approx(course, abs=1e-12)
    assert FtlLeader("lv", ["fv"]).report(0.0, nav(0.0), plan).course == pytest.approx(course, abs=1e-12)


def test_errors() -> None:
    with pytest.raises(ConfigError, match=r"name='' : name the leader"):
        FtlLeader("", ["fv"])
    with pytest.raises(ConfigError, match=r"followers=\('fv', 'lv'\) include the leader 'lv'"):
        FtlLeader("lv", ["fv", "lv"])
    lv = FtlLeader("lv", ["fv"])
    with pytest.raises(MessageError, match=r"NavSample.vehicle='fv' is not this leader 'lv'"):
        lv.step(0.0, NavSample(0.0, "fv", 0.0, 0.0, 0.0, 0.0, 0.0), PLAN, [])

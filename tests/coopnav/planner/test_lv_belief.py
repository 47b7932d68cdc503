"""Tests for coopnav.planner.lv_belief: the LV's last report flown forward along its plan."""

from __future__ import annotations

import dataclasses
import math

import pytest

from coopnav.errors import MessageError
from coopnav.messages import StatusReport
from coopnav.planner.lv_belief import is_retask, predict_report

#: Sent at t=10 from (0, 0), north at 2 m/s to (100, 0), then east to (100, 50).
REPORT = StatusReport(
    t_sent=10.0, t_received=12.0, vehicle="lv", north=0.0, east=0.0, depth=3.0, course=0.0, speed=2.0,
    current_wp=(100.0, 0.0), next_wp=(100.0, 50.0),
)  # fmt: skip


def state(r: StatusReport) -> tuple[float, float, float, float]:
    return (r.north, r.east, r.course, r.speed)


def test_along_the_first_leg() -> None:
    p = predict_report(REPORT, 20.0)
    assert state(p) == pytest.approx((20.0, 0.0, 0.0, 2.0), abs=1e-12)
    assert (p.t_sent, p.t_received, p.current_wp, p.next_wp) == (20.0, 20.0, (100.0, 0.0), (100.0, 50.0))
    assert (p.vehicle, p.depth) == ("lv", 3.0)


def test_at_the_send_time_is_the_report_itself_sent_now() -> None:
    assert predict_report(REPORT, 10.0) == dataclasses.replace(REPORT, t_received=10.0)


def test_through_the_current_waypoint_onto_the_next_leg() -> None:
    p = predict_report(REPORT, 70.0)  # 120 m: 100 to (100, 0), 20 along the east leg
    assert state(p) == pytest.approx((100.0, 20.0, math.pi / 2, 2.0), abs=1e-12)
    assert (p.current_wp, p.next_wp) == ((100.0, 50.0), None)


def test_first_leg_keeps_the_reported_course() -> None:
    # 1 m east of the track: it closes on the waypoint, but the course is the track's.
    r = dataclasses.replace(REPORT, east=1.0, course=0.0)
    p = predict_report(r, 20.0)
    bearing = math.atan2(-1.0, 100.0)
    assert (p.north, p.east) == pytest.approx((20.0 * math.cos(bearing), 1.0 + 20.0 * math.sin(bearing)), abs=1e-12)
    assert p.course == 0.0


def test_stops_at_the_last_waypoint_without_a_next_one() -> None:
    last = dataclasses.replace(REPORT, next_wp=None)
    p = predict_report(last, 70.0)
    assert state(p) == pytest.approx((100.0, 0.0, 0.0, 0.0), abs=1e-12)
    assert (p.current_wp, p.next_wp) == (None, None)
    before = predict_report(last, 50.0)  # 80 m: still on its way, at speed
    assert state(before) == pytest.approx((80.0, 0.0, 0.0, 2.0), abs=1e-12)
    assert before.current_wp == (100.0, 0.0)


def test_plan_used_up_holds_the_lv_at_its_last_known_waypoint() -> None:
    p = predict_report(REPORT, 100.0)  # 180 m of flight: 150 to (100, 50), then held there
    assert state(p) == pytest.approx((100.0, 50.0, math.pi / 2, 0.0), abs=1e-12)
    assert (p.current_wp, p.next_wp) == (None, None)


def test_no_waypoint_dead_reckons_along_the_course() -> None:
    r = dataclasses.replace(REPORT, current_wp=None, next_wp=None, course=math.pi)
    assert state(predict_report(r, 15.0)) == pytest.approx((-10.0, 0.0, math.pi, 2.0), abs=1e-12)


@pytest.mark.parametrize("t", [9.0, math.nan, math.inf])
def test_time_before_the_report_raises(t: float) -> None:
    with pytest.raises(MessageError, match=rf"prediction time t={t!r} precedes StatusReport.t_sent=10\.0"):
        predict_report(REPORT, t)


@pytest.mark.parametrize(
    ("current_wp", "known", "expected"),
    [
        ((100.0, 0.0), ((100.0, 0.0), (100.0, 50.0)), False),  # the one being followed
        ((100.0, 50.0), ((100.0, 0.0), (100.0, 50.0)), False),  # the known next one: advancing
        ((0.0, 12.0), ((100.0, 0.0), (100.0, 50.0)), True),  # a new plan
        ((100.0, 0.0), (), True),  # nothing known yet
        (None, ((100.0, 0.0),), False),  # the LV is done: no new plan
    ],
)
def test_is_retask(
    current_wp: tuple[float, float] | None, known: tuple[tuple[float, float], ...], expected: bool
) -> None:
    assert is_retask(dataclasses.replace(REPORT, current_wp=current_wp, next_wp=None), known) is expected

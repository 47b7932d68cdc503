"""Tests for coopnav.planner.ftl_follower: the FV's FTL state machine (Fig. 59)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, Point2, RelativeEstimate, StatusReport
from coopnav.planner import FollowerAction, FtlFollower, FtlFollowerConfig
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.loiter import LOITER_SPEED_MPS
from coopnav.planner.lv_belief import predict_report

FV_DEPTH_M = 5.0
LV_DEPTH_M = 2.0
TPS: tuple[Point2, ...] = ((-40.0, 30.0), (-40.0, -30.0))


def nav(t: float, north: float, east: float) -> NavSample:
    return NavSample(t=t, vehicle="fv", north=north, east=east, depth=FV_DEPTH_M, heading=0.0, speed=1.0)


def report(
    t_sent: float,
    north: float,
    east: float,
    course: float,
    current_wp: Point2 | None,
    next_wp: Point2 | None = None,
    *,
    speed: float = 1.0,
    t_received: float | None = None,
) -> StatusReport:
    return StatusReport(
        t_sent=t_sent, t_received=t_sent if t_received is None else t_received, vehicle="lv", north=north,
        east=east, depth=LV_DEPTH_M, course=course, speed=speed, current_wp=current_wp, next_wp=next_wp,
    )  # fmt: skip


#: LV at (50, 0) going north at 1 m/s to (100, 0), then east to (100, 50): carrot (92, 0).
R0 = report(0.0, 50.0, 0.0, 0.0, (100.0, 0.0), (100.0, 50.0))
#: The same LV on a long first leg to (300, 0), then (300, 300): carrot (292, 0).
LONG = report(0.0, 50.0, 0.0, 0.0, (300.0, 0.0), (300.0, 300.0))


def step(
    fv: FtlFollower,
    t: float,
    pos: Point2,
    rep: StatusReport | None = None,
    range_m: float | None = None,
    correction: RelativeEstimate | None = None,
) -> FollowerAction:
    return fv.step(t, nav(t, *pos), rep, correction, (0.0, 0.0), range_m)


def following(first: StatusReport = R0, config: FtlFollowerConfig | None = None) -> FtlFollower:
    """A follower that asked at t=0 (from (0, 0)) and got ``first`` at t=1."""
    fv = FtlFollower("fv", "lv", config)
    step(fv, 0.0, (0.0, 0.0))
    assert step(fv, 1.0, (0.0, 0.0), first).state == "follow"
    return fv


def in_track() -> FtlFollower:
    """Following R0, reached the carrot at t=61 (asking) and completing the LV's track to (100, 0)."""
    fv = following()
    assert step(fv, 61.0, (90.0, 0.0)).state == "complete_track"
    return fv


def dist(a: Point2, b: Point2) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


# --- await_status --------------------------------------------------------------------------------


def test_starts_awaiting_holds_and_asks_once() -> None:
    fv = FtlFollower("fv", "lv")
    first = step(fv, 0.0, (3.0, 4.0))
    assert (first.state, first.request_status, first.waypoint, first.speed) == ("await_status", True, (3.0, 4.0), 1.0)
    assert (first.request_range, first.reason) == (False, "awaiting status")
    second = step(fv, 1.0, (30.0, 40.0))  # holds where it started
    assert (second.state, second.request_status, second.waypoint) == ("await_status", False, (3.0, 4.0))
    assert (fv.status_requests, fv.range_requests, fv.lv_estimate) == (1, 0, None)


def test_await_to_follow_on_report() -> None:
    fv = FtlFollower("fv", "lv")
    step(fv, 0.0, (0.0, 0.0))
    act = step(fv, 1.0, (0.0, 0.0), dataclasses.replace(R0, t_received=1.0))
    assert (act.state, act.request_status, act.reason) == ("follow", False, "status report: following")
    assert act.waypoint == pytest.approx((92.0, 0.0), abs=1e-12)
    # Eq. 32: 92 m to the carrot while the LV, predicted to (51, 0), has 49 m to go at 1 m/s.
    assert act.speed == pytest.approx(92.0 / 49.0, abs=1e-12)
    assert fv.lv_estimate == pytest.approx((51.0, 0.0), abs=1e-12)


# --- follow -> complete_track --------------------------------------------------------------------


def test_carrot_arrival_asks_when_no_report_said_the_lv_turned() -> None:
    fv = following()
    before = step(fv, 60.0, (86.0, 0.0))  # 6 m short of the carrot: outside 5 m
    assert (before.state, before.request_status) == ("follow", False)
    act = step(fv, 61.0, (90.0, 0.0))
    # The prediction has the LV 11 m into its next leg, but only a report counts as "it turned".
    assert fv.lv_estimate == pytest.approx((100.0, 11.0), abs=1e-12)
    assert (act.state, act.request_status) == ("complete_track", True)
    assert act.reason == "carrot reached: completing the LV's track"
    assert act.waypoint == pytest.approx((100.0, 0.0), abs=1e-12)  # the LV's waypoint
    assert act.speed == 1.0  # 2 m to the carrot: the minimum
    assert fv.status_requests == 2
    after = step(fv, 62.0, (91.0, 0.0))
    assert (after.state, after.request_status, after.speed) == ("complete_track", False, 1.0)
    assert after.waypoint == pytest.approx((100.0, 0.0), abs=1e-12)


def test_carrot_arrival_does_not_ask_after_an_unasked_report_of_the_turn() -> None:
    fv = following()
    # The LV's unasked report on reaching (100, 0): it advances along the known plan.
    turned = step(fv, 50.0, (70.0, 0.0), report(50.0, 100.0, 0.0, math.pi / 2, (100.0, 50.0), (120.0, 50.0)))
    assert (turned.state, turned.reason) == ("follow", "following the carrot")
    assert turned.waypoint == pytest.approx((92.0, 0.0), abs=1e-12)  # still the leg to (100, 0)
    act = step(fv, 61.0, (90.0, 0.0))
    assert (act.state, act.request_status) == ("complete_track", False)
    assert fv.status_requests == 1


def test_carrot_arrival_does_not_ask_within_the_status_timeout_of_the_last_request() -> None:
    fv = following()
    # 20 s after the request at t=0, and 20 m ahead of the LV: beside its track, so the carrot and
    # the LV's waypoint are moved to the FV's side of it (it must not cross the track ahead of the LV).
    act = step(fv, 20.0, (90.0, -9.0))
    assert (act.state, act.request_status) == ("complete_track", False)
    assert act.waypoint == pytest.approx((100.0, -8.0), abs=1e-12)
    assert fv.status_requests == 1


# --- complete_track -> follow / await_status -----------------------------------------------------


def test_complete_track_to_follow_on_the_predicted_next_leg() -> None:
    fv = in_track()  # no answer to the t=61 request
    act = step(fv, 70.0, (98.0, 0.0))
    assert (act.state, act.reason) == ("follow", "track complete: next LV leg")
    assert act.waypoint == pytest.approx((100.0, 42.0), abs=1e-12)  # 8 m astern of (100, 50) heading east
    assert fv.lv_estimate == pytest.approx((100.0, 20.0), abs=1e-12)


def test_complete_track_to_follow_on_the_reported_next_leg() -> None:
    fv = following()
    step(fv, 50.0, (70.0, 0.0), report(50.0, 100.0, 0.0, math.pi / 2, (100.0, 50.0), (120.0, 50.0)))
    step(fv, 61.0, (90.0, 0.0))
    act = step(fv, 70.0, (98.0, 0.0))
    assert (act.state, act.reason) == ("follow", "track complete: next LV leg")
    assert act.waypoint == pytest.approx((100.0, 42.0), abs=1e-12)


def test_complete_track_to_await_status_when_the_plan_is_used_up() -> None:
    last = report(0.0, 20.0, 0.0, 0.0, (100.0, 0.0))  # the LV's last waypoint: no next one
    fv = following(last)
    # Ahead of the LV, the FV flies beside its track (its waypoints on its side, the clearance out).
    assert step(fv, 61.0, (91.0, -9.0)).state == "complete_track"
    act = step(fv, 70.0, (99.0, -9.0))
    assert (act.state, act.reason, act.waypoint) == ("await_status", "track complete: awaiting status", (99.0, -9.0))
    assert act.speed == 1.0
    # The LV is predicted to stop on its last waypoint at t=80, 9.06 m from the hold point: it stands.
    held = step(fv, 80.0, (99.0, -9.0))
    assert fv.lv_estimate == pytest.approx((100.0, 0.0), abs=1e-12)
    assert held.state == "await_status"
    assert held.waypoint == (99.0, -9.0)


def test_await_status_follows_again_when_the_prediction_reaches_a_new_waypoint() -> None:
    # Done with (100, 0) before the prediction passed it: await, then follow once it has.
    fv2 = following(report(0.0, 20.0, 0.0, 0.0, (100.0, 0.0), (100.0, 50.0)))
    assert step(fv2, 61.0, (91.0, -9.0)).state == "complete_track"  # beside the track, ahead of the LV
    assert step(fv2, 70.0, (99.0, -9.0)).state == "await_status"  # the LV at (90, 0), still short of it
    act = step(fv2, 85.0, (99.0, -9.0))  # the LV predicted 5 m into the east leg: the FV astern of it
    assert act.state == "follow"
    assert act.waypoint == pytest.approx((100.0, 42.0), abs=1e-12)


# --- reports while following -----------------------------------------------------------------------


def test_retask_report_in_follow_follows_the_new_plan_at_once() -> None:
    fv = following()
    act = step(fv, 10.0, (5.0, 0.0), report(10.0, 60.0, 0.0, math.pi / 2, (60.0, 100.0)))
    assert (act.state, act.reason) == ("follow", "LV changed its plan: following the new one")
    assert act.waypoint == pytest.approx((60.0, 92.0), abs=1e-12)


def test_retask_report_in_complete_track_follows_the_new_plan_at_once() -> None:
    fv = in_track()
    act = step(fv, 62.0, (91.0, 0.0), report(62.0, 100.0, 12.0, math.pi, (0.0, 12.0)))
    assert (act.state, act.reason) == ("follow", "LV changed its plan: following the new one")
    # The carrot 8 m astern of (0, 12) heading south, but the LV turned toward the FV, which is now
    # 9 m ahead of it and 12 m to its starboard: it keeps to that side, 8 m off the LV's new track.
    assert act.waypoint == pytest.approx((8.0, 4.0), abs=1e-12)


def test_advancing_report_in_complete_track_keeps_the_track() -> None:
    fv = in_track()
    kept = step(fv, 62.0, (91.0, 0.0), report(62.0, 100.0, 12.0, math.pi / 2, (100.0, 50.0), (120.0, 50.0)))
    assert (kept.state, kept.reason) == ("complete_track", "completing the LV's track")
    assert kept.waypoint == pytest.approx((100.0, 0.0), abs=1e-12)
    done = step(fv, 70.0, (98.0, 0.0))
    assert done.state == "follow"
    assert done.waypoint == pytest.approx((100.0, 42.0), abs=1e-12)


# --- status timeout and loiter -------------------------------------------------------------------


def test_status_timeout_reasks_and_keeps_predicting_then_loiters_after_max_prediction() -> None:
    fv = following(LONG)
    # Carrot arrival (beside the track: the FV is far ahead of the LV): asks, unanswered.
    assert step(fv, 70.0, (292.0, -9.0)).request_status
    asked = {}
    states = {}
    for t in range(71, 252):
        act = step(fv, float(t), (295.0, -20.0))
        asked[t], states[t] = act.request_status, act.state
    assert [t for t, a in asked.items() if a] == [130, 190, 250]  # one request per status timeout
    assert {states[t] for t in range(71, 250)} == {"complete_track"}  # the prediction rides through
    assert (states[250], states[251]) == ("loiter", "loiter")  # 180 s since the t=70 request
    assert fv.status_requests == 5


def test_status_timeout_loiters_at_once_when_the_prediction_is_used_up() -> None:
    fv = in_track()  # asked at t=61
    step(fv, 70.0, (98.0, 0.0))  # on the predicted east leg
    assert step(fv, 120.0, (100.0, 30.0)).state == "follow"
    act = step(fv, 121.0, (100.0, 30.0))  # the LV predicted past (100, 50): nothing left to predict
    assert (act.state, act.request_status) == ("loiter", True)
    assert act.reason == "request unanswered for 60 s and no LV plan left to follow: loitering"
    assert act.waypoint == (110.0, 40.0)  # the box's north-east corner around (100, 30)
    assert act.speed == LOITER_SPEED_MPS
    nxt = step(fv, 130.0, (109.0, 39.0))  # within 5 m of NE: on to SE
    assert (nxt.state, nxt.waypoint, nxt.request_status) == ("loiter", (90.0, 40.0), False)


@pytest.mark.parametrize(("max_prediction_s", "loiter_at"), [(0.0, 130), (60.0, 130), (100.0, 170), (180.0, 250)])
def test_loiter_after_max_prediction_s(max_prediction_s: float, loiter_at: int) -> None:
    fv = following(LONG, FtlFollowerConfig(max_prediction_s=max_prediction_s))
    step(fv, 70.0, (292.0, -9.0))  # the carrot, beside the LV's track ahead of the LV
    states = {t: step(fv, float(t), (295.0, -20.0)).state for t in range(71, 260)}
    first = min(t for t, s in states.items() if s == "loiter")
    assert first == loiter_at
    assert {states[t] for t in range(first, 260)} == {"loiter"}


def test_thesis_behaviour_loiters_at_the_first_timeout() -> None:
    # The thesis's FV: no prediction and no early retry.
    fv = FtlFollower("fv", "lv", FtlFollowerConfig(max_prediction_s=0.0, retry_s=60.0))
    assert step(fv, 0.0, (0.0, 0.0)).request_status
    assert step(fv, 59.0, (0.0, 0.0)).state == "await_status"
    act = step(fv, 60.0, (0.0, 0.0))
    assert (act.state, act.request_status, act.waypoint) == ("loiter", True, (10.0, 10.0))


def test_loiter_entered_in_a_dead_zone_and_left_when_comms_return() -> None:
    fv = in_track()
    step(fv, 70.0, (98.0, 0.0))
    assert step(fv, 121.0, (100.0, 30.0)).state == "loiter"
    back = step(fv, 150.0, (105.0, 35.0), report(148.0, 130.0, 50.0, 0.0, (200.0, 50.0), (200.0, 100.0)))
    assert (back.state, back.reason, back.request_status) == ("follow", "comms back: following", False)
    assert back.waypoint == pytest.approx((192.0, 50.0), abs=1e-12)
    assert fv.lv_estimate == pytest.approx((132.0, 50.0), abs=1e-12)
    # Answered: silence while following is normal, no more requests.
    acts = [step(fv, float(t), (150.0, 20.0)) for t in range(151, 400)]
    assert not any(a.request_status for a in acts)
    assert {a.state for a in acts} == {"follow"}
    assert fv.status_requests == 3  # t=0, t=61 (carrot) and t=121 (timeout)


# --- range check and test points -----------------------------------------------------------------


def tp_follower(**changes: float) -> FtlFollower:
    cfg = FtlFollowerConfig(range_check_period_s=30.0, test_points=TPS, **changes)  # type: ignore[arg-type]
    fv = FtlFollower("fv", "lv", cfg)
    assert step(fv, 0.0, (0.0, 0.0)).request_range  # the first range check
    step(fv, 1.0, (0.0, 0.0), LONG)
    return fv


def test_range_check_within_threshold_does_nothing() -> None:
    fv = tp_follower()
    # LV predicted at (52, 0); 3 m of depth difference; 55 m horizontal is 3 m off.
    act = step(fv, 2.0, (0.0, 0.0), range_m=math.hypot(55.0, LV_DEPTH_M - FV_DEPTH_M))
    assert (act.state, act.reason, fv.procedures) == ("follow", "following the carrot", 0)


def test_range_check_beyond_threshold_flies_the_test_points_in_order() -> None:
    fv = tp_follower()
    act = step(fv, 3.0, (0.0, 0.0), range_m=math.hypot(70.0, 3.0))  # 70 m against 53 m predicted
    assert (act.state, act.reason) == ("test_points", "range check off by +17.0 m: correction procedure")
    assert act.waypoint == pytest.approx((53.0 - 40.0, 30.0), abs=1e-9)  # TP1 in the LV frame
    assert (act.speed, act.request_range, fv.procedures) == (2.0, False, 1)
    ignored = step(fv, 4.0, (5.0, 10.0), range_m=60.0)  # a range before the TP is reached does not count
    assert (ignored.state, ignored.reason) == ("test_points", "correction procedure: TP1")
    at_tp1 = step(fv, 10.0, (20.0, 30.0))
    assert (at_tp1.request_range, at_tp1.speed) == (True, 1.0)  # range here, moving with the LV
    assert at_tp1.waypoint == pytest.approx((20.0, 30.0), abs=1e-9)
    assert not step(fv, 11.0, (21.0, 30.0)).request_range
    to_tp2 = step(fv, 12.0, (22.0, 30.0), range_m=50.0)
    assert (to_tp2.state, to_tp2.reason) == ("test_points", "TP range taken: on to TP2")
    assert to_tp2.waypoint == pytest.approx((22.0, -30.0), abs=1e-9)
    assert step(fv, 20.0, (30.0, -30.0)).request_range
    done = step(fv, 21.0, (31.0, -30.0), range_m=40.0)
    assert (done.state, done.reason) == ("follow", "TP range taken: procedure done, following")
    assert done.waypoint == pytest.approx((292.0, 0.0), abs=1e-9)
    assert (fv.range_requests, fv.procedures, fv.status_requests) == (3, 1, 1)


def test_test_point_timeout_moves_on_and_ends_the_procedure() -> None:
    fv = tp_follower()
    step(fv, 3.0, (0.0, 0.0), range_m=math.hypot(70.0, 3.0))
    assert step(fv, 10.0, (20.0, 30.0)).request_range
    assert step(fv, 69.0, (79.0, 30.0)).reason == "correction procedure: TP1"
    nxt = step(fv, 70.0, (80.0, 30.0))
    assert (nxt.state, nxt.reason) == ("test_points", "no range at the TP: on to TP2")
    assert nxt.waypoint == pytest.approx((80.0, -30.0), abs=1e-9)  # TP2 of the LV predicted at (120, 0)
    assert step(fv, 80.0, (90.0, -30.0)).request_range
    done = step(fv, 140.0, (150.0, -30.0))
    assert (done.state, done.reason) == ("follow", "no range at the TP: procedure done, following")
    assert done.waypoint == pytest.approx((292.0, 0.0), abs=1e-9)


def test_periodic_range_check_counts_requests() -> None:
    fv = FtlFollower("fv", "lv", FtlFollowerConfig(range_check_period_s=100.0))
    ranged = [float(t) for t in range(600) if step(fv, float(t), (0.0, 0.0)).request_range]
    assert ranged == [0.0, 100.0, 200.0, 300.0, 400.0, 500.0]
    assert fv.range_requests == 6
    off = FtlFollower("fv", "lv")
    assert not any(step(off, float(t), (0.0, 0.0)).request_range for t in range(300))
    assert off.range_requests == 0


# --- request counting ----------------------------------------------------------------------------


@pytest.mark.parametrize(("timeout_s", "expected"), [(60.0, 10), (45.0, 14), (600.0, 1)])
def test_status_requests_not_repeated_within_timeout(timeout_s: float, expected: int) -> None:
    fv = FtlFollower("fv", "lv", FtlFollowerConfig(status_timeout_s=timeout_s, retry_s=timeout_s))
    asked = [step(fv, float(t), (0.0, 0.0)).request_status for t in range(600)]
    assert fv.status_requests == expected == math.ceil(600 / timeout_s) == sum(asked)
    assert fv.range_requests == 0


def test_awaiting_status_retries_sooner_then_loiters_and_asks_every_timeout() -> None:
    fv = FtlFollower("fv", "lv")  # retry 15 s, timeout 60 s
    asked = [t for t in range(600) if step(fv, float(t), (0.0, 0.0)).request_status]
    # Retries at 15, 30 and 45 s while awaiting; the t=0 request times out at 60 s -> loiter,
    # which asks once a timeout after the last request: 105 s, then every 60 s.
    assert asked == [0, 15, 30, 45, 105, 165, 225, 285, 345, 405, 465, 525, 585]
    assert fv.state == "loiter"


def test_no_requests_while_following_an_answered_plan() -> None:
    fv = following(LONG)
    acts = [step(fv, float(t), (0.0, 0.0)) for t in range(2, 600)]
    assert not any(a.request_status for a in acts)
    assert {a.state for a in acts} == {"follow"}
    assert fv.status_requests == 1


# --- the safety rule -----------------------------------------------------------------------------


@pytest.mark.parametrize("margin_m", [0.0, 2.0])
def test_safety_when_lv_reported_on_top_of_fv(margin_m: float) -> None:
    cfg = FtlFollowerConfig(ftl=FtlConfig(safety_margin_m=margin_m))
    fv = FtlFollower("fv", "lv", cfg)
    act = step(fv, 0.0, (0.0, 0.0), report(0.0, 0.0, 0.0, 0.0, (5.0, 0.0), speed=0.0))
    # The raw carrot (-3, 0) is 3 m from the LV; it is pushed radially to the clearance.
    assert act.waypoint == pytest.approx((-cfg.ftl.clearance_m, 0.0), abs=1e-12)
    assert fv.lv_estimate == (0.0, 0.0)
    assert dist(act.waypoint, (0.0, 0.0)) >= cfg.ftl.clearance_m - 1e-9


def test_safety_when_lv_reported_exactly_at_the_carrot() -> None:
    fv = FtlFollower("fv", "lv")
    act = step(fv, 0.0, (0.0, 0.0), report(0.0, 92.0, 0.0, 0.0, (100.0, 0.0)))
    assert fv.lv_estimate == (92.0, 0.0)
    assert act.waypoint == pytest.approx((84.0, 0.0), abs=1e-12)  # toward the FV's side


def test_safety_applies_to_loiter_corners_against_the_predicted_lv() -> None:
    fv = in_track()
    step(fv, 70.0, (98.0, 0.0))
    # From t=100 the LV is predicted held at its last known waypoint (100, 50): exactly the NE
    # corner of a box around (90, 40).
    act = step(fv, 121.0, (90.0, 40.0))
    assert act.state == "loiter"
    assert fv.lv_estimate == pytest.approx((100.0, 50.0), abs=1e-12)
    assert dist(act.waypoint, (100.0, 50.0)) == pytest.approx(8.0, abs=1e-9)
    # Pushed toward the FV: along (-1, -1) / sqrt 2.
    assert act.waypoint == pytest.approx((100.0 - 8.0 / math.sqrt(2.0), 50.0 - 8.0 / math.sqrt(2.0)), abs=1e-9)
    for t in range(122, 200):
        a = step(fv, float(t), (90.0, 40.0))
        predicted = predict_report(R0, float(t))
        assert fv.lv_estimate == pytest.approx((predicted.north, predicted.east), abs=1e-9)
        assert dist(a.waypoint, (predicted.north, predicted.east)) >= 8.0 - 1e-9


def test_safety_rule_holds_against_adversarial_reports() -> None:
    rng = np.random.default_rng(3)
    cfg = FtlFollowerConfig(
        ftl=FtlConfig(safety_margin_m=1.5), status_timeout_s=20.0, range_check_period_s=15.0, test_points=TPS,
    )  # fmt: skip
    fv = FtlFollower("fv", "lv", cfg)
    pos = np.zeros(2)
    last: StatusReport | None = None
    states: list[str] = []
    act: FollowerAction | None = None
    for k in range(2000):
        t = 0.5 * k
        if act is not None:  # fly toward the last command, with some noise
            to_go = np.subtract(act.waypoint, pos)
            pos += to_go * min(1.0, 0.5 * act.speed / max(float(np.hypot(*to_go)), 1e-9))
            pos += rng.normal(scale=0.3, size=2)
        rep = None
        if rng.random() < 0.05:
            lv = pos + rng.normal(scale=8.0, size=2)
            wps: list[Point2] = [(float(lv[0] + rng.normal(scale=20.0)), float(lv[1] + rng.normal(scale=20.0)))
                                 for _ in range(2)]  # fmt: skip
            rep = report(
                t, float(lv[0]), float(lv[1]), float(rng.uniform(-math.pi, math.pi)),
                wps[0] if rng.random() < 0.9 else None, wps[1] if rng.random() < 0.5 else None,
                speed=float(rng.uniform(0.0, 1.5)),
            )  # fmt: skip
            last = rep
        range_m = float(rng.uniform(0.0, 80.0)) if rng.random() < 0.1 else None
        correction = RelativeEstimate(t, float(rng.normal()), float(rng.normal()), (1.0, 0.0, 0.0, 1.0))
        act = fv.step(t, nav(t, float(pos[0]), float(pos[1])), rep, correction, (0.0, 0.0), range_m)
        if last is not None:
            states.append(act.state)
            est = fv.lv_estimate
            assert est is not None
            predicted = predict_report(last, t)
            assert est == pytest.approx(
                (predicted.north + correction.offset_north, predicted.east + correction.offset_east), abs=1e-9
            )
            assert dist(act.waypoint, est) >= cfg.ftl.clearance_m - 1e-9
        assert all(math.isfinite(v) for v in (*act.waypoint, act.speed))
    assert {"follow", "test_points"} <= set(states)


# --- errors --------------------------------------------------------------------------------------


def test_names_checked() -> None:
    with pytest.raises(ConfigError, match="cannot follow itself"):
        FtlFollower("fv", "fv")
    with pytest.raises(ConfigError, match=r"name='', leader='lv': name both vehicles"):
        FtlFollower("", "lv")


def test_inputs_checked() -> None:
    fv = FtlFollower("fv", "lv")
    with pytest.raises(MessageError, match=r"NavSample.vehicle='lv' is not this follower 'fv'"):
        fv.step(0.0, NavSample(0.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0), None, None)
    with pytest.raises(MessageError, match=r"StatusReport.vehicle='auv3' is not the leader 'lv'"):
        fv.step(0.0, nav(0.0, 0.0, 0.0), dataclasses.replace(R0, vehicle="auv3"), None)
    with pytest.raises(MessageError, match=r"step time t=nan is not finite"):
        fv.step(math.nan, nav(0.0, 0.0, 0.0), None, None)
    step(fv, 10.0, (0.0, 0.0))
    with pytest.raises(MessageError, match=r"t=9\.0 is not finite or precedes the last step t=10\.0"):
        step(fv, 9.0, (0.0, 0.0))
    for bad in (math.nan, -1.0, math.inf):
        with pytest.raises(MessageError, match=rf"range_m={bad!r} is not a finite non-negative range"):
            step(fv, 11.0, (0.0, 0.0), range_m=bad)
    assert step(fv, 11.0, (0.0, 0.0), range_m=0.0).state == "await_status"  # zero is a range


# --- configuration -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"status_timeout_s": 0.0}, r"status_timeout_s=0\.0 s must be > 0"),
        ({"max_prediction_s": -1.0}, r"max_prediction_s=-1\.0 s must be >= 0"),
        ({"max_prediction_s": math.inf}, r"max_prediction_s=inf s is not a finite number"),
        ({"arrival_radius_m": -1.0}, r"arrival_radius_m=-1\.0 m must be > 0"),
        ({"range_check_period_s": -5.0}, r"range_check_period_s=-5\.0 s must be >= 0"),
        ({"range_check_period_s": math.nan}, r"range_check_period_s=nan s is not a finite number"),
        ({"range_check_threshold_m": 0.0}, r"range_check_threshold_m=0\.0 m must be > 0"),
        ({"test_point_timeout_s": -2.0}, r"test_point_timeout_s=-2\.0 s must be > 0"),
        ({"retry_s": 0.0}, r"retry_s=0\.0 s must be > 0"),
        ({"retry_s": 61.0}, r"retry_s=61\.0 s exceeds status_timeout_s=60\.0 s; retry at most as rarely"),
        ({"test_points": ((1.0, 2.0), (math.nan, 0.0)), "range_check_period_s": 30.0},
         r"test_points\[1\]=\(nan, 0\.0\) is not a finite \(ahead, starboard\) pair"),
        ({"test_points": ((1.0, 2.0, 3.0), (0.0, 0.0)), "range_check_period_s": 30.0},
         r"test_points\[0\]=\(1\.0, 2\.0, 3\.0\) is not a finite"),
        ({"test_points": ((1.0, 2.0),), "range_check_period_s": 30.0}, r"test_points has one point"),
        ({"test_points": TPS}, r"test_points are flown when a range check fails: set range_check_period_s > 0"),
        ({"ftl": "fast"}, r"ftl='fast' is not an FtlConfig"),
    ],
)  # fmt: skip
def test_config_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        FtlFollowerConfig(**kwargs)  # type: ignore[arg-type]


def test_config_defaults() -> None:
    cfg = FtlFollowerConfig()
    assert (cfg.ftl, cfg.status_timeout_s, cfg.max_prediction_s, cfg.arrival_radius_m) == (
        FtlConfig(),
        60.0,
        180.0,
        5.0,
    )
    assert (cfg.range_check_period_s, cfg.range_check_threshold_m, cfg.test_points) == (0.0, 10.0, ())
    assert cfg.test_point_timeout_s == 60.0
    assert cfg.retry_s == 15.0

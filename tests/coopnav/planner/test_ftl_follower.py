"""Tests for coopnav.planner.ftl_follower: the FV's FTL state machine (Fig. 59)."""

from __future__ import annotations

import math

import pytest

from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, Point2, StatusReport
from coopnav.planner.carrot import FtlConfig
from coopnav.planner.ftl_follower import FollowerAction, FollowerConfig, FtlFollower
from coopnav.planner.loiter import LOITER_SPEED_MPS

D_MIN_M = 8.0


def nav(t: float, north: float, east: float) -> NavSample:
    return NavSample(t=t, vehicle="fv", north=north, east=east, depth=5.0, heading=0.0, speed=1.0)


def north_leg(t_sent: float = 0.0, t_received: float | None = None) -> StatusReport:
    """LV at (50, 0) going north at 1 m/s to (100, 0): carrot (92, 0) with d_offset 8 m."""
    return StatusReport(
        t_sent=t_sent, t_received=t_sent if t_received is None else t_received, vehicle="lv",
        north=50.0, east=0.0, depth=2.0, course=0.0, speed=1.0, current_wp=(100.0, 0.0),
    )  # fmt: skip


def east_leg(t_sent: float, t_received: float) -> StatusReport:
    """LV at (100, 10) going east at 1 m/s to (100, 50): carrot (100, 42)."""
    return StatusReport(
        t_sent=t_sent, t_received=t_received, vehicle="lv", north=100.0, east=10.0, depth=2.0,
        course=math.pi / 2, speed=1.0, current_wp=(100.0, 50.0),
    )  # fmt: skip


def run(fv: FtlFollower, t: float, pos: Point2, report: StatusReport | None = None) -> FollowerAction:
    return fv.step(t, nav(t, *pos), report, None, (0.0, 0.0))


def following() -> FtlFollower:
    """A follower that has asked at t=0 and followed the north leg from t=5."""
    fv = FtlFollower("fv", "lv")
    run(fv, 0.0, (0.0, 0.0))
    run(fv, 5.0, (0.0, 0.0), north_leg(t_sent=1.0, t_received=5.0))
    return fv


def in_track() -> FtlFollower:
    """A follower that reached the carrot at t=20 and is completing the LV's track."""
    fv = following()
    assert run(fv, 20.0, (90.0, 0.0)).state == "complete_track"
    return fv


def test_starts_awaiting_and_asks_once() -> None:
    fv = FtlFollower("fv", "lv")
    first = run(fv, 0.0, (3.0, 4.0))
    assert (first.state, first.request_status, first.waypoint) == ("await_status", True, (3.0, 4.0))
    assert first.speed == 1.0
    second = run(fv, 1.0, (3.0, 4.0))
    assert (second.state, second.request_status) == ("await_status", False)
    assert fv.status_requests == 1


def test_await_to_follow_on_report() -> None:
    fv = FtlFollower("fv", "lv")
    run(fv, 0.0, (0.0, 0.0))
    act = run(fv, 10.0, (0.0, 0.0), north_leg(t_sent=0.0, t_received=10.0))
    assert act.state == "follow"
    assert act.waypoint == pytest.approx((92.0, 0.0))
    # Eq. 31: 92 m to go while the LV has 40 m at 1 m/s -> 2.3 m/s, clamped to 2.
    assert act.speed == 2.0
    assert act.request_status is False
    assert act.reason == "status report"


def test_follow_to_complete_track_asks_exactly_on_carrot_arrival() -> None:
    fv = following()
    before = run(fv, 19.0, (86.0, 0.0))  # 6 m short of the carrot: outside 5 m
    assert (before.state, before.request_status) == ("follow", False)
    act = run(fv, 20.0, (90.0, 0.0))
    assert act.state == "complete_track"
    assert act.request_status is True
    assert act.waypoint == pytest.approx((100.0, 0.0))  # the LV's waypoint
    assert act.speed == 1.0  # 2 m to the carrot vs 30 m for the LV: clamped to the minimum
    assert fv.status_requests == 2
    after = run(fv, 21.0, (92.0, 0.0))
    assert (after.state, after.request_status) == ("complete_track", False)


def test_complete_track_to_await_on_reaching_lv_waypoint() -> None:
    fv = in_track()
    act = run(fv, 30.0, (98.0, 0.0))
    assert act.state == "await_status"
    assert act.waypoint == (98.0, 0.0)  # hold where the track ended
    assert act.request_status is False  # already asked at the carrot, 10 s ago
    assert fv.status_requests == 2


def test_unasked_report_in_complete_track_follows_new_plan() -> None:
    fv = in_track()
    # Sent at t=15, before the arrival request at t=20: the LV changed waypoint.
    act = run(fv, 21.0, (95.0, 0.0), east_leg(t_sent=15.0, t_received=21.0))
    assert act.state == "follow"
    assert act.waypoint == pytest.approx((100.0, 42.0))
    assert act.reason == "unasked report: new plan"


def test_answer_in_complete_track_is_kept_until_the_track_is_done() -> None:
    fv = in_track()
    kept = run(fv, 22.0, (94.0, 0.0), east_leg(t_sent=20.5, t_received=22.0))
    assert kept.state == "complete_track"
    assert kept.waypoint == pytest.approx((100.0, 0.0))
    done = run(fv, 30.0, (98.0, 0.0))
    assert done.state == "follow"
    assert done.waypoint == pytest.approx((100.0, 42.0))


def test_timeout_while_following_loiters_around_loss_position() -> None:
    fv = following()  # last report heard at t=5
    assert run(fv, 64.0, (60.0, 0.0)).state == "follow"
    act = run(fv, 65.0, (60.0, 0.0))
    assert act.state == "loiter"
    assert act.waypoint == (70.0, 10.0)  # north-east corner of the box around (60, 0)
    assert act.speed == LOITER_SPEED_MPS
    assert act.request_status is True  # 65 s since the t=0 request
    nxt = run(fv, 80.0, (69.0, 9.0))  # within 5 m of NE: on to SE
    assert (nxt.state, nxt.waypoint, nxt.request_status) == ("loiter", (50.0, 10.0), False)


def test_report_while_loitering_follows() -> None:
    fv = following()
    run(fv, 65.0, (60.0, 0.0))
    act = run(fv, 70.0, (60.0, 0.0), north_leg(t_sent=66.0, t_received=70.0))
    assert act.state == "follow"
    assert act.waypoint == pytest.approx((92.0, 0.0))
    assert act.request_status is False


@pytest.mark.parametrize(("timeout_s", "expected"), [(60.0, 10), (45.0, 14), (600.0, 1)])
def test_status_requests_not_repeated_within_timeout(timeout_s: float, expected: int) -> None:
    fv = FtlFollower("fv", "lv", FollowerConfig(status_timeout_s=timeout_s))
    asked = [run(fv, float(t), (0.0, 0.0)).request_status for t in range(600)]
    assert fv.status_requests == expected == math.ceil(600 / timeout_s) == sum(asked)
    assert fv.range_requests == 0


def test_periodic_range_check_counts_requests() -> None:
    fv = FtlFollower("fv", "lv", FollowerConfig(range_check_period_s=100.0))
    ranged = [float(t) for t in range(600) if run(fv, float(t), (0.0, 0.0)).request_range]
    assert ranged == [0.0, 100.0, 200.0, 300.0, 400.0, 500.0]
    assert fv.range_requests == 6


def test_safety_when_lv_reported_on_top_of_fv() -> None:
    fv = FtlFollower("fv", "lv")
    report = StatusReport(
        t_sent=0.0, t_received=0.0, vehicle="lv", north=0.0, east=0.0, depth=2.0, course=0.0,
        speed=0.0, current_wp=(5.0, 0.0),
    )  # fmt: skip
    act = fv.step(0.0, nav(0.0, 0.0, 0.0), report, None, (0.0, 0.0))
    # The raw carrot (-3, 0) is 3 m from the LV; it is pushed astern to d_min.
    assert act.waypoint == pytest.approx((-D_MIN_M, 0.0))
    assert math.hypot(*act.waypoint) >= D_MIN_M - 1e-9


def test_safety_applies_to_loiter_corners() -> None:
    fv = FtlFollower("fv", "lv")
    report = StatusReport(
        t_sent=0.0, t_received=0.0, vehicle="lv", north=10.0, east=10.0, depth=2.0, course=0.0,
        speed=0.0, current_wp=(50.0, 10.0),
    )  # fmt: skip
    run(fv, 0.0, (0.0, 0.0), report)
    act = run(fv, 60.0, (0.0, 0.0))  # box NE corner (10, 10) is on the LV estimate
    assert act.state == "loiter"
    assert math.hypot(act.waypoint[0] - 10.0, act.waypoint[1] - 10.0) == pytest.approx(D_MIN_M)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"status_timeout_s": 0.0}, r"status_timeout_s=0\.0 s must be > 0"),
        ({"arrival_radius_m": -1.0}, r"arrival_radius_m=-1\.0 m must be > 0"),
        ({"range_check_period_s": -5.0}, r"range_check_period_s=-5\.0 s must be >= 0"),
        ({"range_check_period_s": math.nan}, r"range_check_period_s=nan s is not a finite number"),
        ({"ftl": "fast"}, r"ftl='fast' is not an FtlConfig"),
    ],
)
def test_config_validation(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        FollowerConfig(**kwargs)  # type: ignore[arg-type]


def test_config_defaults() -> None:
    cfg = FollowerConfig()
    assert (cfg.ftl, cfg.status_timeout_s, cfg.arrival_radius_m, cfg.range_check_period_s) == (
        FtlConfig(), 60.0, 5.0, 0.0,
    )  # fmt: skip


def test_names_and_inputs_checked() -> None:
    with pytest.raises(ConfigError, match="cannot follow itself"):
        FtlFollower("fv", "fv")
    fv = FtlFollower("fv", "lv")
    with pytest.raises(MessageError, match=r"NavSample.vehicle='lv' is not this follower 'fv'"):
        fv.step(0.0, NavSample(0.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0), None, None)
    run(fv, 10.0, (0.0, 0.0))
    with pytest.raises(MessageError, match=r"precedes the last step t=10\.0"):
        run(fv, 9.0, (0.0, 0.0))

"""Tests for the safety rule's LV-way test and the range-error floor of the carrot's allowance."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.errors import ConfigError
from coopnav.messages import NavSample, Point2, RelativeEstimate, StatusReport
from coopnav.planner import FtlFollower, FtlFollowerConfig
from coopnav.planner.carrot import uncertainty_allowance
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.safety import in_lv_way, lv_frame, safe_waypoint, way_speed

# d_min 8 m and no margin: the clearance is 8 m.
CFG = FtlConfig()
TOL = 1e-9
#: The LV at the origin flying north to (100, 0).
LV: Point2 = (0.0, 0.0)
NORTH = 0.0
LV_WP: Point2 = (100.0, 0.0)
coords = st.floats(min_value=-500.0, max_value=500.0, allow_nan=False)
points = st.tuples(coords, coords)


def test_lv_frame_is_ahead_and_starboard() -> None:
    assert lv_frame((3.0, 4.0), LV, NORTH) == pytest.approx((3.0, 4.0), abs=TOL)
    # Heading east, north of the LV is to port.
    assert lv_frame((3.0, 4.0), LV, math.pi / 2) == pytest.approx((4.0, -3.0), abs=TOL)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((50.0, 5.0), True),  # ahead, inside the clearance of the track
        ((50.0, -9.0), False),  # ahead, beside the track
        ((-5.0, 0.0), False),  # astern: the radial rule's business
        ((107.0, 0.0), True),  # past the waypoint by less than the clearance
        ((109.0, 0.0), False),  # beyond: the LV turns there
    ],
)
def test_in_lv_way(point: Point2, expected: bool) -> None:
    assert in_lv_way(CFG, point, LV, NORTH, LV_WP) is expected


def test_fv_ahead_in_the_way_leaves_forward_to_its_own_side() -> None:
    # The FV 20 m ahead, 2 m to starboard; for the carrot on the track ahead it steers out at once:
    # a clearance (8 m) ahead of itself and 8 m to starboard.
    point, moved = safe_waypoint(CFG, (92.0, 0.0), (20.0, 2.0), LV, lv_course=NORTH, lv_wp=LV_WP)
    assert moved
    assert point == pytest.approx((28.0, 8.0), abs=TOL)
    # Holding where it is would stay in the way: the hold point goes forward and to starboard.
    point, moved = safe_waypoint(CFG, (20.0, 0.0), (20.0, 0.0), LV, lv_course=NORTH, lv_wp=LV_WP)
    assert moved
    assert point == pytest.approx((28.0, 8.0), abs=TOL)


def test_fv_ahead_steps_aside_its_turn_radius_past_the_lvs_way() -> None:
    # With a 7.2 m turn radius the clearance is 15.2 m; the FV in the way 2 m to starboard steers
    # 15.2 + 7.2 m to starboard, so that it leaves the way rather than closing on its edge.
    cfg = FtlConfig(safety_margin_m=7.2)
    point, moved = safe_waypoint(cfg, (92.0, 0.0), (20.0, 2.0), LV, lv_course=NORTH, lv_wp=LV_WP)
    assert moved
    assert point == pytest.approx((20.0 + cfg.clearance_m, cfg.clearance_m + cfg.safety_margin_m), abs=TOL)
    assert not in_lv_way(cfg, point, LV, NORTH, LV_WP)
    # Out of the way on its own side, a carrot at least the clearance off the track is left alone.
    assert safe_waypoint(cfg, (92.0, 16.0), (20.0, 18.0), LV, lv_course=NORTH, lv_wp=LV_WP) == ((92.0, 16.0), False)


def test_fv_inside_d_min_and_closing_turns_straight_away() -> None:
    # 6 m astern of the LV (d_min 8 m), its carrot beyond the LV: it would close further, so it
    # steers straight astern to the clearance (15.2 m) plus the turn radius, 22.4 m from the LV.
    cfg = FtlConfig(safety_margin_m=7.2)
    point, moved = safe_waypoint(cfg, (92.0, 0.0), (-6.0, 0.0), LV, lv_course=NORTH, lv_wp=LV_WP)
    assert moved
    assert point == pytest.approx((-cfg.clearance_m - cfg.safety_margin_m, 0.0), abs=TOL)
    # A way that opens the gap (to a point astern and beside it) is kept; so is any way with leave=False,
    # and 10 m astern (inside the clearance, where a follower flies, but not d_min) the carrot stands.
    assert safe_waypoint(cfg, (-30.0, -5.0), (-6.0, 0.0), LV) == ((-30.0, -5.0), False)
    assert safe_waypoint(cfg, (92.0, 0.0), (-6.0, 0.0), LV, leave=False) == ((92.0, 0.0), False)
    assert safe_waypoint(cfg, (92.0, 0.0), (-10.0, 0.0), LV) == ((92.0, 0.0), False)


def test_fv_ahead_does_not_cross_the_lv_track() -> None:
    # The FV ahead on the LV's port side; a carrot astern of the LV is reached along that side.
    point, moved = safe_waypoint(CFG, (-20.0, 0.0), (20.0, -12.0), LV, lv_course=NORTH, lv_wp=LV_WP)
    assert moved
    assert point == pytest.approx((-20.0, -8.0), abs=TOL)
    # A point on its own side, clear of the track, is left alone.
    assert safe_waypoint(CFG, (-20.0, -9.0), (20.0, -12.0), LV, lv_course=NORTH, lv_wp=LV_WP) == ((-20.0, -9.0), False)


def test_fv_astern_or_without_a_waypoint_keeps_the_carrot() -> None:
    assert safe_waypoint(CFG, (92.0, 0.0), (-20.0, 0.0), LV, lv_course=NORTH, lv_wp=LV_WP) == ((92.0, 0.0), False)
    assert safe_waypoint(CFG, (92.0, 0.0), (20.0, 2.0), LV, lv_course=NORTH) == ((92.0, 0.0), False)
    # Past the LV's turn (beyond its waypoint plus the clearance) the track says nothing.
    assert safe_waypoint(CFG, (50.0, 0.0), (120.0, 0.0), LV, lv_course=NORTH, lv_wp=LV_WP) == ((50.0, 0.0), False)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(proposed=points, fv=points, lv=points, wp=points, course=st.floats(min_value=-math.pi, max_value=math.pi))
def test_way_rule_keeps_the_radial_clearance(
    proposed: Point2, fv: Point2, lv: Point2, wp: Point2, course: float
) -> None:
    point, _ = safe_waypoint(CFG, proposed, fv, lv, lv_course=course, lv_wp=wp)
    assert math.dist(point, lv) >= CFG.clearance_m - 1e-6
    fv_ahead, fv_side = lv_frame(fv, lv, course)
    reach = max(lv_frame(wp, lv, course)[0], 0.0) + CFG.clearance_m
    if 0.0 < fv_ahead < reach:
        # Ahead of the LV the FV's waypoint is on its own side, clear of the track, or past the turn.
        ahead, side = lv_frame(point, lv, course)
        own = -1.0 if fv_side < 0.0 else 1.0
        assert side * own >= CFG.clearance_m - 1e-6 or ahead >= reach


def test_way_speed() -> None:
    slow = 1.0
    # In the way, leaving forward: full speed; leaving backward (passing the LV): as planned.
    assert way_speed(CFG, slow, (20.0, 0.0), (28.0, 8.0), LV, NORTH, LV_WP) == CFG.fv_max_speed_mps
    assert way_speed(CFG, slow, (20.0, 0.0), (-20.0, 8.0), LV, NORTH, LV_WP) == slow
    # Out of the way (astern, or beside the track): as planned.
    assert way_speed(CFG, slow, (-20.0, 0.0), (28.0, 8.0), LV, NORTH, LV_WP) == slow
    assert way_speed(CFG, slow, (20.0, 9.0), (28.0, 9.0), LV, NORTH, LV_WP) == slow


def test_allowance_is_at_least_the_error_a_range_showed() -> None:
    cfg = FtlConfig(offset_rule="along")
    unit = (1.0, 0.0, 0.0, 1.0)
    assert uncertainty_allowance(cfg, unit, (1.0, 0.0)) == pytest.approx(cfg.separation_z, abs=TOL)
    assert uncertainty_allowance(cfg, unit, (1.0, 0.0), 2.0) == pytest.approx(cfg.separation_z, abs=TOL)
    assert uncertainty_allowance(cfg, unit, (1.0, 0.0), 10.0) == 10.0
    assert uncertainty_allowance(FtlConfig(offset_sigmas=3.0), unit, (1.0, 0.0), 10.0) == 10.0
    with pytest.raises(ConfigError, match="observed_error_m"):
        uncertainty_allowance(cfg, unit, (1.0, 0.0), -1.0)


# --- the follower: two ranges in a row that disagree widen the carrot's offset -----------------

FV_DEPTH_M, LV_DEPTH_M = 5.0, 2.0
#: The LV at (50, 0) flying north at 1 m/s to (300, 0); the FV at the origin.
REPORT = StatusReport(t_sent=0.0, t_received=0.0, vehicle="lv", north=50.0, east=0.0, depth=LV_DEPTH_M,
                      course=NORTH, speed=1.0, current_wp=(300.0, 0.0), next_wp=(300.0, 300.0))  # fmt: skip
CORRECTION = RelativeEstimate(t=0.0, offset_north=0.0, offset_east=0.0, covariance=(1.0, 0.0, 0.0, 1.0))


def _slant(horizontal_m: float) -> float:
    return math.hypot(horizontal_m, FV_DEPTH_M - LV_DEPTH_M)


def _carrot_north(fv: FtlFollower, t: float, range_m: float | None) -> float:
    own = NavSample(t=t, vehicle="fv", north=0.0, east=0.0, depth=FV_DEPTH_M, heading=0.0, speed=1.0)
    action = fv.step(t, own, REPORT if t == 0.0 else None, CORRECTION, (0.0, 0.0), range_m)
    assert action.state == "follow"
    return action.waypoint[0]


def test_follower_widens_the_offset_after_two_ranges_that_disagree() -> None:
    cfg = FtlFollowerConfig(ftl=FtlConfig(offset_rule="along"))
    fv = FtlFollower("fv", "lv", cfg)
    z = cfg.ftl.separation_z  # the covariance's allowance: one-metre sigma along the line
    assert _carrot_north(fv, 0.0, None) == pytest.approx(300.0 - 8.0 - z, abs=TOL)
    # One range 20 m short of the predicted 60 m may be spurious: the offset stands.
    assert _carrot_north(fv, 10.0, _slant(40.0)) == pytest.approx(300.0 - 8.0 - z, abs=1e-6)
    # A second one 15 m short: the estimate is at least 15 m wrong.
    assert _carrot_north(fv, 20.0, _slant(55.0)) == pytest.approx(300.0 - 8.0 - 15.0, abs=1e-6)
    # A range that agrees again ends it.
    assert _carrot_north(fv, 30.0, _slant(80.0)) == pytest.approx(300.0 - 8.0 - z, abs=1e-6)

"""Tests for coopnav.planner.carrot: Eqs. 26-32, the safety rule and plan()."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from coopnav.errors import ConfigError, MessageError
from coopnav.frames import unit_vector
from coopnav.messages import Point2, RelativeEstimate, StatusReport
from coopnav.planner.carrot import carrot_waypoint, fv_speed, largest_sigma, offset_distance, plan, sigma_along
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.safety import clamp_speed, gap_limited_speed, safe_waypoint

# Eq. 32 alone: the gap limit (tested on its own below) would cap speeds near the LV.
CFG = FtlConfig(gap_gain_per_s=0.0)
TOL = 1e-9
courses = st.floats(min_value=-math.pi, max_value=math.pi, exclude_max=True, allow_nan=False)
coords = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)
points = st.tuples(coords, coords)


def dist(a: Point2, b: Point2) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


# --- configuration -------------------------------------------------------------------------


def test_defaults_are_the_thesis_values() -> None:
    assert (CFG.d_min_m, CFG.lv_error_rate_percent_dt, CFG.fv_error_rate_percent_dt) == (8.0, 3.0, 3.0)
    assert (CFG.fv_min_speed_mps, CFG.fv_max_speed_mps, CFG.safety_margin_m) == (1.0, 2.0, 0.0)
    assert FtlConfig(d_min_m=8.0, safety_margin_m=2.5).clearance_m == 10.5


@pytest.mark.parametrize(
    ("changes", "pattern"),
    [
        ({"fv_min_speed_mps": 2.5}, r"fv_min_speed_mps=2\.5 exceeds fv_max_speed_mps=2\.0"),
        ({"d_min_m": -1.0}, r"d_min_m=-1\.0 m must be > 0"),
        ({"d_min_m": 0.0}, r"d_min_m=0\.0 m must be > 0"),
        ({"d_min_m": math.nan}, r"d_min_m=nan m is not a finite number"),
        ({"lv_error_rate_percent_dt": -0.1}, r"lv_error_rate_percent_dt=-0\.1 % is outside \[0, 100\]"),
        ({"fv_error_rate_percent_dt": 101.0}, r"fv_error_rate_percent_dt=101\.0 % is outside \[0, 100\]"),
        ({"fv_min_speed_mps": -1.0}, r"fv_min_speed_mps=-1\.0 m/s must be >= 0"),
        ({"fv_max_speed_mps": 0.0}, r"fv_max_speed_mps=0\.0 m/s must be > 0"),
        ({"safety_margin_m": -0.5}, r"safety_margin_m=-0\.5 m must be >= 0"),
        ({"offset_sigmas": -1.0}, r"offset_sigmas=-1\.0 must be >= 0"),
        ({"offset_sigmas": math.inf}, r"offset_sigmas=inf is not a finite number"),
        ({"offset_rule": "widest"}, r"offset_rule='widest'; use one of largest, along"),
        ({"collision_probability": 0.0}, r"collision_probability=0\.0 must be > 0 and < 0\.5"),
        ({"collision_probability": 0.5}, r"collision_probability=0\.5 must be > 0 and < 0\.5"),
        ({"collision_probability": math.nan}, r"collision_probability=nan is not a finite number"),
        ({"gap_gain_per_s": -0.1}, r"gap_gain_per_s=-0\.1 1/s must be >= 0"),
        ({"gap_gain_per_s": math.nan}, r"gap_gain_per_s=nan 1/s is not a finite number"),
    ],
)
def test_config_rejects_bad_fields_by_name(changes: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        dataclasses.replace(CFG, **changes)


def test_config_is_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        CFG.d_min_m = 1.0  # type: ignore[misc]


# --- Eq. 27 --------------------------------------------------------------------------------


def test_offset_distance_thesis_example() -> None:
    # 1000 m x 3 % + 500 m x 3 % + 8 m = 30 + 15 + 8.
    assert offset_distance(CFG, 1000.0, 500.0) == pytest.approx(53.0, abs=1e-12)


def test_offset_distance_uses_each_vehicles_own_rate() -> None:
    cfg = FtlConfig(d_min_m=5.0, lv_error_rate_percent_dt=1.0, fv_error_rate_percent_dt=4.0)
    assert offset_distance(cfg, 200.0, 100.0) == pytest.approx(2.0 + 4.0 + 5.0, abs=1e-12)
    assert offset_distance(cfg, 0.0, 0.0) == 5.0


def test_offset_distance_rejects_negative_distance() -> None:
    with pytest.raises(ConfigError, match=r"fv_distance_since_correction_m=-1\.0 m must be >= 0"):
        offset_distance(CFG, 10.0, -1.0)


# --- Eqs. 26, 29, 30 -------------------------------------------------------------------------


def test_carrot_explicit_courses() -> None:
    north_course = carrot_waypoint((100.0, 50.0), 0.0, 20.0)
    assert north_course == pytest.approx((80.0, 50.0), abs=1e-12)  # south of the waypoint
    east_course = carrot_waypoint((100.0, 50.0), math.pi / 2, 20.0)
    assert east_course == pytest.approx((100.0, 30.0), abs=1e-12)  # west of the waypoint


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(course=courses, wp=points, d=st.floats(min_value=0.1, max_value=500.0))
@example(course=-math.pi, wp=(0.0, 0.0), d=8.0)
def test_carrot_is_d_offset_directly_astern(course: float, wp: Point2, d: float) -> None:
    carrot = carrot_waypoint(wp, course, d)
    back = np.array([wp[0] - carrot[0], wp[1] - carrot[1]])
    u = unit_vector(course)
    assert math.hypot(*back) == pytest.approx(d, rel=1e-12, abs=1e-9)
    assert float(back @ u) > 0.0
    # Parallel: no component across the course.
    assert abs(float(back[0] * u[1] - back[1] * u[0])) <= 1e-9
    np.testing.assert_allclose(back, d * u, atol=1e-9)


def test_carrot_rejects_negative_offset() -> None:
    with pytest.raises(ConfigError, match="d_offset"):
        carrot_waypoint((0.0, 0.0), 0.0, -1.0)


# --- Eqs. 31-32 ------------------------------------------------------------------------------


def test_speed_far_carrot_is_max() -> None:
    # LV needs 100 s; FV needs 1000 m in that time -> 10 m/s wanted, 2 m/s allowed.
    assert fv_speed(CFG, (0.0, 0.0), (1000.0, 0.0), (0.0, 50.0), (150.0, 50.0), 1.5) == 2.0


def test_speed_near_carrot_is_min() -> None:
    # 10 m in 100 s -> 0.1 m/s wanted, 1 m/s is the floor.
    assert fv_speed(CFG, (0.0, 0.0), (10.0, 0.0), (0.0, 50.0), (150.0, 50.0), 1.5) == 1.0


def test_speed_in_between_is_eq_31_32() -> None:
    # Eq. 31: LV 150 m at 1.5 m/s -> 100 s. Eq. 32: FV 3-4-5 triangle, 150 m / 100 s = 1.5 m/s.
    speed = fv_speed(CFG, (0.0, 0.0), (90.0, 120.0), (0.0, 50.0), (150.0, 50.0), 1.5)
    assert speed == pytest.approx(1.5, abs=1e-12)
    speed = fv_speed(CFG, (0.0, 0.0), (0.0, 130.0), (0.0, 50.0), (100.0, 50.0), 1.0)
    assert speed == pytest.approx(1.3, abs=1e-12)


def test_speed_lv_at_waypoint_is_max_without_division() -> None:
    assert fv_speed(CFG, (0.0, 0.0), (30.0, 0.0), (50.0, 50.0), (50.0, 50.0), 1.5) == 2.0
    assert fv_speed(CFG, (0.0, 0.0), (30.0, 0.0), (50.0, 50.0), (50.0, 50.0), 0.0) == 2.0


def test_speed_lv_stopped_is_min_without_division() -> None:
    assert fv_speed(CFG, (0.0, 0.0), (30.0, 0.0), (0.0, 50.0), (150.0, 50.0), 0.0) == 1.0


def test_speed_fv_at_carrot_is_min() -> None:
    assert fv_speed(CFG, (30.0, 0.0), (30.0, 0.0), (50.0, 50.0), (50.0, 50.0), 1.5) == 1.0


def test_speed_lv_past_its_waypoint_counts_as_arrived() -> None:
    # Waypoint 10 m behind an LV heading north: without the course Eq. 31 gives 10 / 1.5 s.
    args = (CFG, (0.0, 0.0), (12.0, 0.0), (60.0, 0.0), (50.0, 0.0), 1.5)
    assert fv_speed(*args) == pytest.approx(1.8, abs=1e-12)
    assert fv_speed(*args, lv_course=0.0) == 2.0
    assert fv_speed(*args, lv_course=math.pi) == pytest.approx(1.8, abs=1e-12)


def test_clamp_speed() -> None:
    assert (clamp_speed(CFG, 0.2), clamp_speed(CFG, 1.4), clamp_speed(CFG, 9.0)) == (1.0, 1.4, 2.0)


# --- the safety rule -------------------------------------------------------------------------


def test_safe_point_far_enough_is_unchanged() -> None:
    point, adjusted = safe_waypoint(CFG, (20.0, 0.0), (40.0, 0.0), (0.0, 0.0))
    assert (point, adjusted) == ((20.0, 0.0), False)
    point, adjusted = safe_waypoint(CFG, (8.0, 0.0), (40.0, 0.0), (0.0, 0.0))  # exactly d_min
    assert (point, adjusted) == ((8.0, 0.0), False)


def test_safe_point_too_close_moves_radially() -> None:
    cfg = FtlConfig(safety_margin_m=2.0)
    point, adjusted = safe_waypoint(cfg, (3.0, 4.0), (40.0, 0.0), (0.0, 0.0))
    assert adjusted
    assert point == pytest.approx((6.0, 8.0), abs=1e-12)  # same bearing, 10 m out


def test_carrot_on_lv_estimate_goes_to_fv_side() -> None:
    point, adjusted = safe_waypoint(CFG, (5.0, 5.0), (5.0, -25.0), (5.0, 5.0))
    assert adjusted
    assert point == pytest.approx((5.0, -3.0), abs=1e-12)


def test_everything_coincident_goes_astern_or_south() -> None:
    point, adjusted = safe_waypoint(CFG, (1.0, 1.0), (1.0, 1.0), (1.0, 1.0), lv_course=math.pi / 2)
    assert adjusted
    assert point == pytest.approx((1.0, -7.0), abs=1e-12)  # astern of an LV heading east
    point, _ = safe_waypoint(CFG, (1.0, 1.0), (1.0, 1.0), (1.0, 1.0))
    assert point == pytest.approx((-7.0, 1.0), abs=1e-12)  # documented fallback: due south


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(
    proposed=points,
    fv=points,
    lv=points,
    margin=st.floats(min_value=0.0, max_value=20.0),
    course=st.none() | courses,
    near=st.booleans(),
)
def test_safety_rule_holds_for_any_points(
    proposed: Point2, fv: Point2, lv: Point2, margin: float, course: float | None, near: bool
) -> None:
    cfg = FtlConfig(safety_margin_m=margin)
    if near:  # bias half the cases inside the clearance, where the rule has work to do
        proposed = (lv[0] + proposed[0] * 1e-3, lv[1] + proposed[1] * 1e-3)
    point, adjusted = safe_waypoint(cfg, proposed, fv, lv, lv_course=course)
    assert all(math.isfinite(v) for v in point)
    assert dist(point, lv) >= cfg.clearance_m - TOL
    out = (fv[0] - lv[0], fv[1] - lv[1])
    closing = (proposed[0] - fv[0]) * out[0] + (proposed[1] - fv[1]) * out[1] < 0.0
    if 1e-9 <= dist(fv, lv) < cfg.d_min_m and closing:
        # Inside d_min on a way that closes: straight away from the LV, a turn radius past the clearance.
        assert adjusted
        assert dist(point, lv) == pytest.approx(cfg.clearance_m + margin, rel=1e-9)
        assert (point[0] - lv[0]) * out[1] - (point[1] - lv[1]) * out[0] == pytest.approx(0.0, abs=1e-6)
    elif dist(proposed, lv) >= cfg.clearance_m:
        assert (point, adjusted) == (proposed, False)
    else:
        assert adjusted
        assert dist(point, lv) == pytest.approx(cfg.clearance_m, abs=TOL)


# --- plan() ----------------------------------------------------------------------------------

REPORT = StatusReport(
    t_sent=10.0,
    t_received=12.0,
    vehicle="lv",
    north=0.0,
    east=0.0,
    depth=5.0,
    course=0.0,
    speed=1.5,
    current_wp=(300.0, 0.0),
)
CORRECTION = RelativeEstimate(t=9.0, offset_north=4.0, offset_east=-3.0, covariance=(1.0, 0.0, 0.0, 1.0))


def test_plan_without_correction() -> None:
    cmd = plan(CFG, REPORT, None, (-40.0, 0.0), 1000.0, 500.0, t=14.0)
    assert cmd.d_offset_m == pytest.approx(53.0, abs=1e-12)
    assert cmd.carrot == pytest.approx((247.0, 0.0), abs=1e-12)
    assert cmd.waypoint == cmd.carrot
    assert not cmd.safety_adjusted
    assert cmd.lv_estimate == pytest.approx((6.0, 0.0), abs=1e-12)  # 4 s at 1.5 m/s north
    # Eq. 31: 294 m / 1.5 m/s = 196 s; Eq. 32: 287 m / 196 s.
    assert cmd.speed == pytest.approx(287.0 / 196.0, abs=1e-12)


def test_plan_correction_moves_carrot_and_estimate_by_the_correction() -> None:
    plain = plan(CFG, REPORT, None, (-40.0, 0.0), 1000.0, 500.0, t=14.0)
    corrected = plan(CFG, REPORT, CORRECTION, (-40.0, 0.0), 1000.0, 500.0, t=14.0)
    shift = np.array([4.0, -3.0])
    np.testing.assert_allclose(np.subtract(corrected.carrot, plain.carrot), shift, atol=1e-12)
    np.testing.assert_allclose(np.subtract(corrected.lv_estimate, plain.lv_estimate), shift, atol=1e-12)
    assert corrected.carrot == pytest.approx((251.0, -3.0), abs=1e-12)


def test_plan_extrapolates_along_reported_course() -> None:
    report = dataclasses.replace(REPORT, course=math.pi / 2, speed=2.0, current_wp=(0.0, 300.0))
    cmd = plan(CFG, report, CORRECTION, (0.0, -50.0), 0.0, 0.0, t=20.0)
    assert cmd.lv_estimate == pytest.approx((4.0, -3.0 + 20.0), abs=1e-12)
    assert cmd.carrot == pytest.approx((4.0, 297.0 - 8.0), abs=1e-12)  # d_offset = d_min


def test_plan_without_current_waypoint_puts_carrot_astern_of_lv() -> None:
    report = dataclasses.replace(REPORT, current_wp=None, speed=1.2)
    cmd = plan(CFG, report, CORRECTION, (-40.0, 0.0), 0.0, 0.0, t=15.0)
    assert cmd.lv_estimate == pytest.approx((4.0 + 6.0, -3.0), abs=1e-12)
    assert cmd.carrot == pytest.approx((10.0 - 8.0, -3.0), abs=1e-12)
    assert not cmd.safety_adjusted  # exactly d_min astern is allowed
    assert cmd.speed == pytest.approx(1.2, abs=1e-12)  # station keeping at the LV's speed


def test_plan_lv_reported_on_top_of_fv_stays_clear() -> None:
    # An adversarial report: the LV sits on the FV and its waypoint is on itself.
    report = dataclasses.replace(REPORT, north=-40.0, east=0.0, speed=0.0, current_wp=(-40.0, 0.0))
    for cfg in (FtlConfig(safety_margin_m=1.0), dataclasses.replace(CFG, safety_margin_m=1.0)):
        cmd = plan(cfg, report, None, (-40.0, 0.0), 0.0, 0.0, t=10.0)
        assert dist(cmd.waypoint, cmd.lv_estimate) >= cfg.clearance_m - TOL
        assert cmd.waypoint == pytest.approx((-49.0, 0.0), abs=1e-12)  # pushed astern of the LV
        assert all(math.isfinite(v) for v in (*cmd.waypoint, cmd.speed))
    # Eq. 32 alone races the FV: the LV is at its waypoint and the FV is not at the carrot.
    assert (
        plan(dataclasses.replace(CFG, safety_margin_m=1.0), report, None, (-40.0, 0.0), 0.0, 0.0, t=10.0).speed == 2.0
    )
    # The gap limit (default gain): 9 m inside d_offset + margin of a stopped LV -> the minimum speed.
    assert plan(FtlConfig(safety_margin_m=1.0), report, None, (-40.0, 0.0), 0.0, 0.0, t=10.0).speed == 1.0


def test_plan_safety_moves_carrot_when_lv_is_past_its_waypoint() -> None:
    # The LV has run 4 m past its waypoint, so the carrot (8 m astern of the waypoint) is 12 m
    # behind the LV: fine. With a 10 m margin (18 m clearance) it must be pushed back.
    report = dataclasses.replace(REPORT, north=4.0, current_wp=(0.0, 0.0))
    cfg = FtlConfig(safety_margin_m=10.0)
    cmd = plan(cfg, report, None, (-40.0, 0.0), 0.0, 0.0, t=10.0)
    assert cmd.safety_adjusted
    assert cmd.waypoint == pytest.approx((4.0 - 18.0, 0.0), abs=1e-12)
    assert cmd.speed == 2.0  # past its waypoint counts as arrived


def test_plan_rejects_time_before_report() -> None:
    with pytest.raises(MessageError, match=r"t=9\.0 precedes StatusReport.t_sent=10\.0"):
        plan(CFG, REPORT, None, (0.0, 0.0), 0.0, 0.0, t=9.0)


def test_plan_gap_limit_caps_eq_32_near_the_lv() -> None:
    # A short leg: the LV is 10 m from its waypoint, the FV 12 m astern of the LV. Eq. 32 wants
    # 14 m x 1.5 / 10 m = 2.1 m/s (2 after the clamp); the gap limit 1.5 + 0.1 x (12 - 8) = 1.9.
    report = dataclasses.replace(REPORT, current_wp=(10.0, 0.0))
    assert plan(CFG, report, None, (-12.0, 0.0), 0.0, 0.0, t=10.0).speed == 2.0
    limited = plan(FtlConfig(), report, None, (-12.0, 0.0), 0.0, 0.0, t=10.0)
    assert limited.speed == pytest.approx(1.9, abs=1e-12)
    assert limited.carrot == pytest.approx((2.0, 0.0), abs=1e-12)  # the geometry is unchanged


def test_plan_adds_offset_sigmas_of_the_correction() -> None:
    cfg = dataclasses.replace(CFG, offset_sigmas=3.0)
    correction = dataclasses.replace(CORRECTION, covariance=(4.0, 0.0, 0.0, 1.0))  # largest sigma 2 m
    cmd = plan(cfg, REPORT, correction, (-40.0, 0.0), 1000.0, 500.0, t=14.0)
    assert cmd.d_offset_m == pytest.approx(53.0 + 3.0 * 2.0, abs=1e-12)
    assert cmd.carrot == pytest.approx((304.0 - 59.0, -3.0), abs=1e-12)
    # No correction: no covariance to add. offset_sigmas = 0: Eq. 27 alone.
    assert plan(cfg, REPORT, None, (-40.0, 0.0), 1000.0, 500.0, t=14.0).d_offset_m == pytest.approx(53.0)
    assert plan(CFG, REPORT, correction, (-40.0, 0.0), 1000.0, 500.0, t=14.0).d_offset_m == pytest.approx(53.0)


def test_plan_along_keeps_the_separations_quantile_of_the_line_between_the_vehicles() -> None:
    cfg = dataclasses.replace(CFG, offset_rule="along")
    assert cfg.separation_z == pytest.approx(3.719016, abs=1e-6)  # Phi^-1(1 - 1e-4)
    correction = dataclasses.replace(CORRECTION, covariance=(4.0, 0.0, 0.0, 1.0))  # 2 m north, 1 m east
    # The LV estimate is (10, -3) at t = 14 (see the test above); the FV astern, then abeam of it.
    astern = plan(cfg, REPORT, correction, (-40.0, -3.0), 1000.0, 500.0, t=14.0)
    abeam = plan(cfg, REPORT, correction, (10.0, 37.0), 1000.0, 500.0, t=14.0)
    assert astern.d_offset_m == pytest.approx(53.0 + cfg.separation_z * 2.0, abs=1e-12)
    assert abeam.d_offset_m == pytest.approx(53.0 + cfg.separation_z * 1.0, abs=1e-12)
    # The FV on the LV estimate: the line is astern of the LV's course (north), so north's sigma.
    on_top = plan(cfg, REPORT, correction, (10.0, -3.0), 1000.0, 500.0, t=14.0)
    assert on_top.d_offset_m == pytest.approx(astern.d_offset_m, abs=1e-12)


@pytest.mark.parametrize(
    ("covariance", "direction", "expected"),
    [
        ((4.0, 0.0, 0.0, 1.0), (1.0, 0.0), 2.0),
        ((4.0, 0.0, 0.0, 1.0), (0.0, -1.0), 1.0),
        # Correlated: along (1, 1)/sqrt 2 the variance is (2 + 2 x 1.5 + 2) / 2 = 3.5.
        ((2.0, 1.5, 1.5, 2.0), (math.sqrt(0.5), math.sqrt(0.5)), math.sqrt(3.5)),
        ((0.0, 0.0, 0.0, 0.0), (1.0, 0.0), 0.0),
    ],
)
def test_sigma_along(covariance: tuple[float, float, float, float], direction: tuple[float, float],
                     expected: float) -> None:  # fmt: skip
    assert sigma_along(covariance, direction) == pytest.approx(expected, abs=TOL)
    assert sigma_along(covariance, direction) <= largest_sigma(covariance) + TOL


# --- largest_sigma and the gap limit ------------------------------------------------------------


@pytest.mark.parametrize(
    ("covariance", "expected"),
    [
        ((4.0, 0.0, 0.0, 1.0), 2.0),
        ((1.0, 0.0, 0.0, 9.0), 3.0),
        ((2.0, 1.0, 1.0, 2.0), math.sqrt(3.0)),
        ((0.0, 0.0, 0.0, 0.0), 0.0),
    ],
)
def test_largest_sigma_explicit(covariance: tuple[float, float, float, float], expected: float) -> None:
    assert largest_sigma(covariance) == pytest.approx(expected, abs=1e-12)


def test_largest_sigma_matches_numpy_on_random_spd_matrices() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        a = rng.normal(scale=rng.uniform(0.01, 50.0), size=(2, 2))
        cov = a @ a.T + 1e-6 * np.eye(2)
        expected = math.sqrt(float(np.linalg.eigvalsh(cov).max()))
        got = largest_sigma((float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1])))
        assert got == pytest.approx(expected, rel=1e-9)


GAP = FtlConfig()  # gap_gain_per_s = 0.1, d_min 8 m, speeds 1-2 m/s


@pytest.mark.parametrize(
    ("distance_m", "expected"),
    [
        (100.0, 1.7),  # far: Eq. 32's 1.7 m/s is kept
        (10.0, 1.7),  # 1.5 + 0.1 x 2 = 1.7: just binding
        (9.0, 1.6),  # 1.5 + 0.1 x 1
        (5.0, 1.2),  # inside d_offset: slower than the LV, the gap opens
        (0.0, 1.0),  # 1.5 - 0.8 = 0.7, clamped to the minimum
    ],
)
def test_gap_limited_speed(distance_m: float, expected: float) -> None:
    speed = gap_limited_speed(GAP, 1.7, (0.0, 0.0), (0.0, distance_m), 1.5, 8.0)
    assert speed == pytest.approx(expected, abs=1e-12)


def test_gap_limited_speed_counts_the_safety_margin_and_clamps() -> None:
    cfg = FtlConfig(safety_margin_m=2.0)
    # 12 m from the LV with d_offset 8 m and a 2 m margin: 1.5 + 0.1 x 2 = 1.7.
    assert gap_limited_speed(cfg, 2.0, (0.0, 0.0), (12.0, 0.0), 1.5, 8.0) == pytest.approx(1.7, abs=1e-12)
    assert gap_limited_speed(cfg, 5.0, (0.0, 0.0), (500.0, 0.0), 1.5, 8.0) == 2.0  # clamped to the maximum
    assert gap_limited_speed(cfg, 0.1, (0.0, 0.0), (500.0, 0.0), 1.5, 8.0) == 1.0  # and to the minimum
    # Gain 0: Eq. 32 alone, clamped.
    assert gap_limited_speed(CFG, 1.7, (0.0, 0.0), (0.0, 0.0), 1.5, 8.0) == 1.7


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    speed=st.floats(min_value=0.0, max_value=5.0),
    distance=st.floats(min_value=0.0, max_value=500.0),
    lv_speed=st.floats(min_value=0.0, max_value=3.0),
    d_offset=st.floats(min_value=8.0, max_value=100.0),
    gain=st.floats(min_value=0.0, max_value=1.0),
)
def test_gap_limit_never_exceeds_eq_32_and_stays_in_limits(
    speed: float, distance: float, lv_speed: float, d_offset: float, gain: float
) -> None:
    cfg = FtlConfig(gap_gain_per_s=gain)
    got = gap_limited_speed(cfg, speed, (0.0, 0.0), (distance, 0.0), lv_speed, d_offset)
    assert cfg.fv_min_speed_mps <= got <= cfg.fv_max_speed_mps
    assert got <= clamp_speed(cfg, speed) + TOL
    if gain > 0.0 and distance < d_offset:  # inside d_offset: slower than the LV unless at the floor
        assert got <= max(lv_speed, cfg.fv_min_speed_mps) + TOL

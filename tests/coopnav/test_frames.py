"""Tests for coopnav.frames: angle wrapping, rotation, courses and normals."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.errors import ConfigError
from coopnav.frames import carried, course_of, deg_to_rad, left_normal, rotate, unit_vector, wrap_angle

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

ANGLES = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)
COORDS = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)
VECTORS = st.tuples(COORDS, COORDS)


def angular_distance(a: float, b: float) -> float:
    """Smallest absolute difference between two angles, modulo 2 pi."""
    d = (a - b) % (2.0 * math.pi)
    return min(d, 2.0 * math.pi - d)


# --- wrap_angle -------------------------------------------------------------------


@SETTINGS
@given(ANGLES)
@example(float(np.nextafter(-math.pi, -math.inf)))
@example(float(np.nextafter(math.pi, 0.0)))
@example(-3 * math.pi)
def test_wrap_angle_range_and_equivalence(theta: float) -> None:
    w = float(wrap_angle(theta))
    assert -math.pi <= w < math.pi
    # Same angle: differs from the input by a whole number of turns.
    turns = (theta - w) / (2.0 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-12)


@SETTINGS
@given(ANGLES)
@example(float(np.nextafter(-math.pi, -math.inf)))
@example(float(np.nextafter(-3 * math.pi, -math.inf)))
def test_wrap_angle_idempotent(theta: float) -> None:
    once = float(wrap_angle(theta))
    twice = float(wrap_angle(once))
    assert twice == pytest.approx(once, abs=1e-14)


@pytest.mark.parametrize(
    ("theta", "expected"),
    [
        (0.0, 0.0),
        (math.pi / 2, math.pi / 2),
        (-math.pi / 2, -math.pi / 2),
        (math.pi, -math.pi),  # half-open: +pi maps to -pi
        (-math.pi, -math.pi),
        (3 * math.pi / 2, -math.pi / 2),
        (-3 * math.pi / 2, math.pi / 2),
        (2 * math.pi, 0.0),
        (7.0, 7.0 - 2 * math.pi),
        (-7.0, -7.0 + 2 * math.pi),
    ],
)
def test_wrap_angle_known_values(theta: float, expected: float) -> None:
    assert float(wrap_angle(theta)) == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_just_below_minus_pi_stays_half_open() -> None:
    # The largest float below -pi is -pi - 4.4e-16: the same angle as -pi to within
    # an ulp, so it must wrap to [-pi, pi) and be a fixed point of wrapping.
    theta = float(np.nextafter(-math.pi, -math.inf))
    w = float(wrap_angle(theta))
    assert -math.pi <= w < math.pi, f"wrap_angle({theta!r}) = {w!r} is outside [-pi, pi)"
    assert float(wrap_angle(w)) == w


def test_wrap_angle_keeps_shape() -> None:
    theta = np.linspace(-20.0, 20.0, 24).reshape(2, 3, 4)
    w = wrap_angle(theta)
    assert w.shape == (2, 3, 4)
    assert w.dtype == np.float64
    np.testing.assert_allclose(np.cos(w), np.cos(theta), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(theta), atol=1e-12)


# --- rotate -----------------------------------------------------------------------


#: A rotated component, c x - s y: a sine and a cosine (LIBM_ULPS each), a product each and a sum.
ROTATED_OPS = 2 * LIBM_ULPS + 3


def test_rotate_north_by_quarter_turn_is_east() -> None:
    np.testing.assert_allclose(rotate([1.0, 0.0], math.pi / 2), [0.0, 1.0], atol=float_tolerance(1.0, ROTATED_OPS))
    np.testing.assert_allclose(rotate([0.0, 1.0], math.pi / 2), [-1.0, 0.0], atol=float_tolerance(1.0, ROTATED_OPS))
    np.testing.assert_allclose(rotate([3.0, 4.0], math.pi), [-3.0, -4.0], atol=float_tolerance(5.0, ROTATED_OPS))
    np.testing.assert_allclose(rotate([3.0, 4.0], 0.0), [3.0, 4.0], atol=0.0)


@SETTINGS
@given(VECTORS, ANGLES, ANGLES)
def test_rotate_composes(v: tuple[float, float], a: float, b: float) -> None:
    composed = rotate(rotate(v, a), b)
    direct = rotate(v, a + b)
    np.testing.assert_allclose(composed, direct, atol=1e-9 * (1.0 + math.hypot(*v)))


@SETTINGS
@given(VECTORS, ANGLES)
def test_rotate_preserves_length_and_adds_course(v: tuple[float, float], a: float) -> None:
    out = rotate(v, a)
    length = math.hypot(*v)
    assert float(np.hypot(*out)) == pytest.approx(length, rel=1e-12, abs=1e-12)
    if length > 1e-3:
        got = float(course_of(out))
        want = float(course_of(v)) + a
        assert angular_distance(got, want) < 1e-9


def test_rotate_broadcasts_angles_against_vectors() -> None:
    v = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 3.0]])
    theta = np.array([0.1, 0.2, 0.3])
    out = rotate(v, theta)
    assert out.shape == (3, 2)
    # numpy may run an array's sines through another SIMD loop than a scalar's: two results, each
    # within ROTATED_OPS roundings of the exact one.
    for i in range(3):
        tol = 2.0 * float_tolerance(float(np.hypot(*v[i])), ROTATED_OPS)
        np.testing.assert_allclose(out[i], rotate(v[i], theta[i]), atol=tol)
    # One vector, many angles.
    fan = rotate([1.0, 0.0], np.array([0.0, math.pi / 2, math.pi]))
    np.testing.assert_allclose(fan, [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]], atol=float_tolerance(1.0, ROTATED_OPS))


# --- unit_vector and course_of ----------------------------------------------------


@SETTINGS
@given(ANGLES)
def test_course_of_unit_vector_is_wrapped_angle(theta: float) -> None:
    u = unit_vector(theta)
    assert float(np.hypot(*u)) == pytest.approx(1.0, abs=float_tolerance(1.0, 2 * LIBM_ULPS + 1))
    course = float(course_of(u))
    wrapped = float(wrap_angle(theta))
    assert -math.pi < course <= math.pi
    assert angular_distance(course, wrapped) < 1e-12
    # Away from the +-pi seam the two conventions agree numerically, not just modulo 2 pi.
    if abs(wrapped) < math.pi - 1e-9:
        assert course == pytest.approx(wrapped, abs=1e-12)


def test_unit_vector_and_course_cardinal_points() -> None:
    cardinal = float_tolerance(1.0, LIBM_ULPS)  # one cosine or sine each
    np.testing.assert_allclose(unit_vector(0.0), [1.0, 0.0], atol=cardinal)
    np.testing.assert_allclose(unit_vector(math.pi / 2), [0.0, 1.0], atol=cardinal)
    np.testing.assert_allclose(unit_vector(-math.pi / 2), [0.0, -1.0], atol=cardinal)
    assert unit_vector(np.zeros((4, 5))).shape == (4, 5, 2)
    assert float(course_of([0.0, 1.0])) == pytest.approx(math.pi / 2)  # east
    assert float(course_of([-1.0, 0.0])) == pytest.approx(math.pi)  # south: +pi, not -pi
    assert float(course_of([0.0, -1.0])) == pytest.approx(-math.pi / 2)  # west
    assert float(course_of([1.0, 1.0])) == pytest.approx(math.pi / 4)  # north-east


@SETTINGS
@given(ANGLES)
def test_unit_vector_of_one_heading_matches_the_array_path(theta: float) -> None:
    # The scalar fast path (libm) and numpy's vectorised cosine may differ in the last ulp.
    one, batch = unit_vector(theta), unit_vector(np.array([theta]))[0]
    assert one.shape == (2,)
    assert one.dtype == np.float64
    np.testing.assert_allclose(one, batch, rtol=0.0, atol=float_tolerance(1.0, 2 * LIBM_ULPS))
    np.testing.assert_array_equal(unit_vector(np.float64(theta)), one)


# --- left_normal ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("heading", "port"),
    [
        ((1.0, 0.0), (0.0, -1.0)),  # heading north: port is west
        ((0.0, 1.0), (1.0, 0.0)),  # heading east: port is north
        ((-1.0, 0.0), (0.0, 1.0)),  # heading south: port is east
        ((0.0, -1.0), (-1.0, 0.0)),  # heading west: port is south
    ],
)
def test_left_normal_points_to_port(heading: tuple[float, float], port: tuple[float, float]) -> None:
    np.testing.assert_array_equal(left_normal(heading), port)


@SETTINGS
@given(VECTORS)
def test_left_normal_is_minus_quarter_turn(v: tuple[float, float]) -> None:
    n = left_normal(v)
    np.testing.assert_allclose(n, rotate(v, -math.pi / 2), atol=1e-12 * (1.0 + math.hypot(*v)))
    assert float(n @ np.asarray(v)) == pytest.approx(0.0, abs=1e-9 * (1.0 + math.hypot(*v)) ** 2)
    assert float(np.hypot(*n)) == pytest.approx(math.hypot(*v), rel=1e-15)


# --- deg_to_rad -------------------------------------------------------------------


def test_deg_to_rad_converts() -> None:
    assert deg_to_rad(90.0, name="course") == pytest.approx(math.pi / 2)
    assert deg_to_rad(-360.0, name="course") == pytest.approx(-2 * math.pi)
    assert deg_to_rad(360.0, name="course") == pytest.approx(2 * math.pi)
    assert deg_to_rad(5.0, name="bias", low=0.0, high=10.0) == pytest.approx(math.radians(5.0))


@pytest.mark.parametrize(
    ("value", "pattern"),
    [
        (361.0, r"compass_bias=361\.0 deg is outside \[-360, 360\]"),
        (-400.0, r"compass_bias=-400\.0 deg is outside \[-360, 360\]"),
        (math.nan, r"compass_bias=nan deg"),
        (math.inf, r"compass_bias=inf deg"),
    ],
)
def test_deg_to_rad_rejects_naming_the_option(value: float, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        deg_to_rad(value, name="compass_bias")


def test_deg_to_rad_custom_bounds_in_message() -> None:
    with pytest.raises(ConfigError, match=r"heading=12\.5 deg is outside \[0, 10\]"):
        deg_to_rad(12.5, name="heading", low=0.0, high=10.0)


# --- carried ----------------------------------------------------------------------

#: Each pose's components pass through two rotations (``rotate``'s ROTATED_OPS each, in
#: GTSAM's between-then-compose), their differences and sums, and the heading wrap.
CARRIED_OPS = 2 * ROTATED_OPS + 6


def test_carried_is_the_anchor_composed_with_the_dr_step() -> None:
    rng = np.random.default_rng(7)
    n = 64
    scale = 1e3
    anchor, anchor_dr, dr = (np.column_stack([rng.uniform(-scale, scale, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
                             for _ in range(3))  # fmt: skip
    got = carried(anchor, anchor_dr, dr)
    for a, a_dr, d, g in zip(anchor, anchor_dr, dr, got, strict=True):
        want = gtsam.Pose2(*a).compose(gtsam.Pose2(*a_dr).between(gtsam.Pose2(*d)))
        # The step's length reaches twice the span, and GTSAM rounds it as often as coopnav.
        tol = float_tolerance(4.0 * scale, CARRIED_OPS)
        np.testing.assert_allclose(g[:2], [want.x(), want.y()], atol=tol)
        assert angular_distance(float(g[2]), want.theta()) <= float_tolerance(3.0 * np.pi, CARRIED_OPS)


def test_carried_from_an_anchor_at_its_own_dr_pose_is_that_anchor() -> None:
    anchor = np.array([[10.0, -5.0, 0.3], [0.0, 0.0, -2.0]])
    dr = np.array([[1.0, 2.0, 1.0], [7.0, 8.0, 3.0]])
    np.testing.assert_array_equal(carried(anchor, dr, dr)[:, :2], anchor[:, :2])
    np.testing.assert_allclose(carried(anchor, dr, dr)[:, 2], wrap_angle(anchor[:, 2]), atol=float_tolerance(np.pi, 4))

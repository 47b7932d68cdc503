"""Tests for coopnav.models.range: slant range, its Jacobians, horizontal projection."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.frames import FloatArray
from coopnav.models import horizontal_range, slant_range
from coopnav.models.range import range_residual

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

COORD = st.floats(-500.0, 500.0, allow_nan=False, allow_infinity=False)
POINT = st.tuples(COORD, COORD)
DZ = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)


def numeric_gradient(a: FloatArray, b: FloatArray, dz: float, wrt: str, h: float) -> FloatArray:
    """Central-difference gradient of the slant range with respect to ``a`` or ``b``."""
    grad = np.zeros(2)
    for k in range(2):
        step = np.zeros(2)
        step[k] = h
        if wrt == "a":
            hi = slant_range(a + step, b, dz).range_m
            lo = slant_range(a - step, b, dz).range_m
        else:
            hi = slant_range(a, b + step, dz).range_m
            lo = slant_range(a, b - step, dz).range_m
        grad[k] = (float(hi) - float(lo)) / (2.0 * h)
    return grad


def test_slant_range_values() -> None:
    assert float(slant_range([3.0, 4.0], [0.0, 0.0]).range_m) == pytest.approx(5.0, abs=1e-15)
    assert float(slant_range([0.0, 0.0], [3.0, 0.0], 4.0).range_m) == pytest.approx(5.0)
    assert float(slant_range([1.0, 1.0], [1.0, 1.0], -12.0).range_m) == pytest.approx(12.0)
    pred = slant_range([10.0, 0.0], [4.0, 8.0])  # horizontal distance 10
    assert float(pred.range_m) == pytest.approx(10.0)
    np.testing.assert_allclose(pred.d_a, [0.6, -0.8], atol=1e-15)
    np.testing.assert_allclose(pred.d_b, [-0.6, 0.8], atol=1e-15)


@SETTINGS
@given(POINT, POINT, DZ)
def test_slant_range_matches_formula(a: tuple[float, float], b: tuple[float, float], dz: float) -> None:
    r = float(slant_range(a, b, dz).range_m)
    expected = math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + dz * dz)
    assert r == pytest.approx(expected, rel=1e-14, abs=1e-12)


@SETTINGS
@given(POINT, POINT, DZ)
def test_slant_range_jacobians_match_central_differences(
    a_in: tuple[float, float], b_in: tuple[float, float], dz: float
) -> None:
    a = np.array(a_in)
    b = np.array(b_in)
    r = float(slant_range(a, b, dz).range_m)
    # Central differences are accurate where the range is not near its kink at r = 0.
    if r < 1.0:
        a = a + np.array([1.0, 0.5])
    pred = slant_range(a, b, dz)
    h = 1e-4
    np.testing.assert_allclose(pred.d_a, numeric_gradient(a, b, dz, "a", h), atol=1e-7)
    np.testing.assert_allclose(pred.d_b, numeric_gradient(a, b, dz, "b", h), atol=1e-7)
    np.testing.assert_array_equal(pred.d_b, -pred.d_a)
    # The horizontal gradient has norm |a - b| / r, below 1 whenever dz != 0.
    horiz = float(np.hypot(*(a - b)))
    assert float(np.hypot(*pred.d_a)) == pytest.approx(horiz / float(pred.range_m), rel=1e-12)


def test_slant_range_jacobian_with_depth_offset_explicit() -> None:
    # a - b = (3, 4), dz = 12: r = 13, gradient (3, 4) / 13.
    pred = slant_range([5.0, 6.0], [2.0, 2.0], 12.0)
    assert float(pred.range_m) == pytest.approx(13.0)
    np.testing.assert_allclose(pred.d_a, [3.0 / 13.0, 4.0 / 13.0], rtol=1e-14)
    num = numeric_gradient(np.array([5.0, 6.0]), np.array([2.0, 2.0]), 12.0, "a", 1e-5)
    np.testing.assert_allclose(pred.d_a, num, atol=1e-9)


def test_slant_range_zero_range_has_zero_subgradient() -> None:
    pred = slant_range([7.0, -3.0], [7.0, -3.0], 0.0)
    assert float(pred.range_m) == 0.0
    np.testing.assert_array_equal(pred.d_a, [0.0, 0.0])
    np.testing.assert_array_equal(pred.d_b, [0.0, 0.0])
    assert np.all(np.isfinite(pred.d_a))


def test_slant_range_vertical_only_has_zero_horizontal_gradient() -> None:
    pred = slant_range([7.0, -3.0], [7.0, -3.0], 5.0)
    assert float(pred.range_m) == 5.0
    np.testing.assert_array_equal(pred.d_a, [0.0, 0.0])


def test_slant_range_broadcasts() -> None:
    a = np.zeros((4, 1, 2))
    b = np.array([[3.0, 4.0], [6.0, 8.0], [0.0, 0.0]])  # (3, 2)
    dz = np.array([0.0, 0.0, 2.0])
    pred = slant_range(a, b, dz)
    assert pred.range_m.shape == (4, 3)
    assert pred.d_a.shape == (4, 3, 2)
    np.testing.assert_allclose(pred.range_m, np.tile([5.0, 10.0, 2.0], (4, 1)))
    np.testing.assert_allclose(pred.d_a[0], [[-0.6, -0.8], [-0.6, -0.8], [0.0, 0.0]])


# --- horizontal_range -------------------------------------------------------------


def test_horizontal_range_projects_with_depth() -> None:
    h = horizontal_range([13.0, 5.0, 10.0], [12.0, -3.0, 0.0])
    np.testing.assert_allclose(h.range_m, [5.0, 4.0, 10.0])
    np.testing.assert_array_equal(h.shortfall_m, [0.0, 0.0, 0.0])


def test_horizontal_range_clamps_spurious_short_range() -> None:
    # A 6 m slant range cannot reach a vehicle 10 m deeper: clamp to 0, report 4 m short.
    h = horizontal_range(6.0, -10.0)
    assert float(h.range_m) == 0.0
    assert float(h.shortfall_m) == pytest.approx(4.0)
    # Exactly |dz|: horizontal range zero but nothing short.
    h = horizontal_range(10.0, 10.0)
    assert float(h.range_m) == 0.0
    assert float(h.shortfall_m) == 0.0


def test_horizontal_range_broadcasts_shortfall_shape() -> None:
    h = horizontal_range(np.array([1.0, 20.0, 30.0]), 15.0)
    assert h.range_m.shape == (3,)
    assert h.shortfall_m.shape == (3,)
    np.testing.assert_allclose(h.shortfall_m, [14.0, 0.0, 0.0])
    np.testing.assert_allclose(h.range_m, [0.0, math.sqrt(175.0), math.sqrt(675.0)])


@SETTINGS
@given(POINT, POINT, DZ)
def test_horizontal_range_inverts_slant_range(a: tuple[float, float], b: tuple[float, float], dz: float) -> None:
    slant = slant_range(a, b, dz).range_m
    h = horizontal_range(slant, dz)
    horiz = math.hypot(a[0] - b[0], a[1] - b[1])
    # Cancellation in r^2 - dz^2 costs digits when the horizontal part is tiny.
    assert float(h.range_m) ** 2 == pytest.approx(horiz**2, abs=1e-9 * (1.0 + dz * dz))
    # Zero up to underflow: squares of |dz| < 1e-154 flush to zero.
    assert float(h.shortfall_m) == pytest.approx(0.0, abs=1e-12)


# --- range_residual ---------------------------------------------------------------


def test_range_residual_gradients() -> None:
    a, b = np.array([3.0, 4.0]), np.array([-1.0, 1.0])
    err, d_a, d_b, r = range_residual(a, b, 4.0, bias_m=0.5, scale=0.1)
    assert r == pytest.approx(5.0)
    assert err == pytest.approx(1.1 * 5.0 + 0.5 - 4.0)
    for i in range(2):
        da = np.zeros(2)
        da[i] = 1e-7
        assert d_a[i] == pytest.approx((range_residual(a + da, b, 4.0, 0.5, 0.1)[0] - err) / 1e-7, abs=1e-5)
        assert d_b[i] == pytest.approx((range_residual(a, b + da, 4.0, 0.5, 0.1)[0] - err) / 1e-7, abs=1e-5)

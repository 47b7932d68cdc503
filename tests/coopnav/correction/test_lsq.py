"""Tests for coopnav.correction.lsq: range residuals, the exact cost Hessian, Laplace covariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from tolerances import float_tolerance

from coopnav.correction import THESIS_LAYOUTS, solve_two_point
from coopnav.correction.lsq import Residuals, cost_hessian, laplace_covariance, residuals
from coopnav.frames import FloatArray, rotate

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

FIG41 = THESIS_LAYOUTS["fig41"].horizontal  # TP1 (-200, 100), TP2 (-200, -100)


def half_sum_sq(c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray) -> float:
    """0.5 * sum_i (sqrt(|c - d_i|^2 + dz_i^2) - R_i)^2, written independently of coopnav."""
    pred = np.sqrt(np.sum((c - d) ** 2, axis=-1) + dz**2)
    return 0.5 * float(np.sum((pred - ranges) ** 2))


def second_differences(c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray, h: float) -> FloatArray:
    """Central second differences of :func:`half_sum_sq` at ``c`` with step ``h``."""
    hess = np.zeros((2, 2))
    eye = np.eye(2) * h
    for i in range(2):
        for j in range(2):
            pp = half_sum_sq(c + eye[i] + eye[j], d, dz, ranges)
            pm = half_sum_sq(c + eye[i] - eye[j], d, dz, ranges)
            mp = half_sum_sq(c - eye[i] + eye[j], d, dz, ranges)
            mm = half_sum_sq(c - eye[i] - eye[j], d, dz, ranges)
            hess[i, j] = (pp - pm - mp + mm) / (4.0 * h * h)
    return hess


def numeric_hessian(c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray, h: float = 1e-2) -> FloatArray:
    """Numerical Hessian of :func:`half_sum_sq`: second differences, Richardson-extrapolated."""
    coarse = second_differences(c, d, dz, ranges, h)
    fine = second_differences(c, d, dz, ranges, h / 2.0)
    return (4.0 * fine - coarse) / 3.0


#: Rounded operations in one range residual: two differences, three squares, two sums, a root, a difference.
RESIDUAL_OPS = 9


def hessian_tolerance(c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray, h: float = 1e-2) -> float:
    """How far :func:`numeric_hessian` may fall from the exact Hessian: its rounding.

    Each cost evaluation errs by at most ``sum_i |r_i| dr_i + K eps J``, where a residual ``r_i``
    (at most its value at ``c`` plus ``2 h``, the stencil's reach) rounds by ``dr_i``, RESIDUAL_OPS
    ulps of its terms. A second difference divides four such errors by ``4 h^2``; Richardson's
    ``(4 fine - coarse) / 3`` weighs the half step's 16 / 3 and the full step's 1 / 3. The
    truncation left after Richardson is ``O(h^4 / range^4)``: 1e-12 or less for the 10 m floor.
    """
    pred = np.sqrt(np.sum((c - d) ** 2, axis=-1) + dz**2)
    res = np.abs(pred - ranges) + 2.0 * h
    rounding = float(np.sum(res * float_tolerance(1.0, RESIDUAL_OPS) * (pred + np.abs(ranges))))
    cost = float_tolerance(0.5 * float(np.sum(res**2)), len(ranges))
    return (16.0 + 1.0) / 3.0 * (rounding + cost) / h**2


def one(c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray) -> Residuals:
    """Residuals of a single procedure as a batch of one."""
    return residuals(c[None], d[None], dz[None], ranges[None])


# --- residuals --------------------------------------------------------------------


def test_residuals_values_and_shapes() -> None:
    d = np.array([[[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]], [[1.0, 1.0], [2.0, 2.0], [3.0, 1.0]]])
    c = np.array([[3.0, 4.0], [1.0, 1.0]])
    dz = np.array([[0.0, 0.0, 12.0], [0.0, 0.0, 0.0]])
    ranges = np.array([[5.0, 8.0, 13.0], [0.0, 1.0, 3.0]])
    res = residuals(c, d, dz, ranges)
    assert res.f.shape == (2, 3)
    assert res.jac.shape == (2, 3, 2)
    assert res.predicted.shape == (2, 3)
    # |(3,4)| = 5; |(-7,4)| = sqrt(65); |(3,-6), dz 12| = sqrt(189).
    np.testing.assert_allclose(res.predicted[0], [5.0, math.sqrt(65.0), math.sqrt(189.0)])
    np.testing.assert_allclose(res.f[0], [0.0, math.sqrt(65.0) - 8.0, math.sqrt(189.0) - 13.0])
    np.testing.assert_allclose(res.jac[0, 0], [0.6, 0.8])
    # The correction sits on TP1 of the second procedure: zero range, zero subgradient.
    assert res.predicted[1, 0] == 0.0
    np.testing.assert_array_equal(res.jac[1, 0], [0.0, 0.0])
    np.testing.assert_allclose(res.f[1], [0.0, math.sqrt(2.0) - 1.0, 2.0 - 3.0])


def test_residuals_broadcast_scalar_depth() -> None:
    d = FIG41[None]
    res = residuals(np.zeros((1, 2)), d, 5.0, np.array([[1.0, 2.0]]))
    expected = math.sqrt(200.0**2 + 100.0**2 + 25.0)
    np.testing.assert_allclose(res.predicted, [[expected, expected]])


# --- cost_hessian vs a numerical Hessian -------------------------------------------


def two_point_configurations() -> list[tuple[str, FloatArray, FloatArray, FloatArray, FloatArray]]:
    """(label, c, d, dz, ranges) at intersecting and non-intersecting two-TP geometries."""
    zeros = np.zeros(2)
    c_true = np.array([12.0, -7.0])
    d = rotate(THESIS_LAYOUTS["fig46"].horizontal, 0.7)
    dz = np.array([15.0, -8.0])
    exact = np.sqrt(np.sum((d - c_true) ** 2, axis=-1) + dz**2)
    configs = [
        ("intersecting, at the solution", c_true, d, dz, exact),
        ("intersecting, off the solution", c_true + np.array([30.0, -45.0]), d, dz, exact),
    ]
    for r1, r2, label in [(50.0, 60.0, "apart"), (50.0, 350.0, "nested"), (350.0, 50.0, "nested 2")]:
        ranges = np.array([r1, r2])
        sol = solve_two_point(FIG41[0], FIG41[1], r1, r2)
        assert not bool(sol.intersects[0])
        configs.append((f"non-intersecting {label}, at the best fit", sol.correction[0], FIG41, zeros, ranges))
        configs.append(
            (f"non-intersecting {label}, off it", sol.correction[0] + np.array([20.0, 9.0]), FIG41, zeros, ranges)
        )
    return configs


CONFIGS = two_point_configurations()


@pytest.mark.parametrize(("label", "c", "d", "dz", "ranges"), CONFIGS, ids=[c[0] for c in CONFIGS])
def test_cost_hessian_matches_numerical_hessian(
    label: str, c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray
) -> None:
    analytic = cost_hessian(one(c, d, dz, ranges))[0]
    numeric = numeric_hessian(c, d, dz, ranges)
    # 2.1e-9 to 5.0e-6 over these (measured 5.7e-12 to 4.2e-8; dropping the residual term r * d2r
    # loses the apart case's whole 0.9 across-baseline curvature).
    np.testing.assert_allclose(analytic, numeric, rtol=0.0, atol=hessian_tolerance(c, d, dz, ranges), err_msg=label)
    np.testing.assert_allclose(analytic, analytic.T, atol=1e-15)


def test_cost_hessian_is_positive_across_baseline_when_circles_miss() -> None:
    # Apart circles: J^T J alone is singular (both gradients along the baseline), but the
    # residual term gives positive curvature across it.
    sol = solve_two_point(FIG41[0], FIG41[1], 50.0, 60.0)
    res = one(sol.correction[0], FIG41, np.zeros(2), np.array([50.0, 60.0]))
    jtj = res.jac[0].T @ res.jac[0]
    assert abs(float(np.linalg.det(jtj))) < 1e-12
    h = cost_hessian(res)[0]
    assert float(np.min(np.linalg.eigvalsh(h))) == pytest.approx(45.0 / 95.0 + 45.0 / 105.0, rel=1e-12)


@SETTINGS
@given(
    st.lists(st.tuples(st.floats(-300, 300), st.floats(-300, 300), st.floats(-40, 40)), min_size=2, max_size=5),
    st.tuples(st.floats(-300, 300), st.floats(-300, 300)),
    st.floats(0.0, 1.0),
    st.integers(0, 2**32 - 1),
)
def test_cost_hessian_matches_numerical_hessian_anywhere(
    tps: list[tuple[float, float, float]], c_in: tuple[float, float], noise_scale: float, seed: int
) -> None:
    arr = np.array(tps)
    d, dz = arr[:, :2], arr[:, 2]
    c = np.array(c_in)
    rng = np.random.default_rng(seed)
    true_c = c + rng.normal(0.0, 30.0, 2)
    ranges = np.sqrt(np.sum((d - true_c) ** 2, axis=-1) + dz**2) + noise_scale * rng.normal(0.0, 20.0, len(d))
    ranges = np.abs(ranges)
    # Second differences need the cost to be smooth within the step: stay clear of the
    # kink where a predicted range is zero.
    pred = np.sqrt(np.sum((d - c) ** 2, axis=-1) + dz**2)
    assume(float(np.min(pred)) >= 10.0)
    analytic = cost_hessian(one(c, d, dz, ranges))[0]
    numeric = numeric_hessian(c, d, dz, ranges)
    # 4e-8 to 2e-5 over 200 such examples, each measured within 2.5 % of its bound.
    np.testing.assert_allclose(analytic, numeric, rtol=0.0, atol=hessian_tolerance(c, d, dz, ranges))


# --- laplace_covariance -------------------------------------------------------------


@pytest.mark.parametrize(("label", "c", "d", "dz", "ranges"), CONFIGS, ids=[c[0] for c in CONFIGS])
@pytest.mark.parametrize("sigma", [0.25, 1.0, 3.0])
def test_laplace_covariance_is_scaled_inverse_hessian(
    label: str, c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray, sigma: float
) -> None:
    res = one(c, d, dz, ranges)
    cov = laplace_covariance(res, sigma)[0]
    numeric = numeric_hessian(c, d, dz, ranges)
    h = cost_hessian(res)[0]
    assert float(np.min(np.linalg.eigvalsh(numeric))) > 0.2  # well-conditioned at all CONFIGS
    np.testing.assert_allclose(cov, sigma**2 * np.linalg.inv(h), rtol=1e-9, err_msg=label)
    np.testing.assert_allclose(cov, sigma**2 * np.linalg.inv(numeric), rtol=1e-4, err_msg=label)
    np.testing.assert_allclose(cov @ h, sigma**2 * np.eye(2), atol=1e-9 * sigma**2)


def test_laplace_covariance_known_value() -> None:
    # At the solution with the LV square to the baseline: range gradients at 45 degrees.
    # TPs (0, -100) and (0, 100) seen from c = (100, 0): g = (1, 1)/sqrt2 and (1, -1)/sqrt2,
    # so J^T J = I and the covariance is sigma^2 I.
    d = np.array([[0.0, -100.0], [0.0, 100.0]])
    c = np.array([100.0, 0.0])
    ranges = np.full(2, math.hypot(100.0, 100.0))
    cov = laplace_covariance(one(c, d, np.zeros(2), ranges), 2.0)[0]
    np.testing.assert_allclose(cov, 4.0 * np.eye(2), atol=1e-12)


def test_laplace_covariance_singular_is_infinite_per_procedure() -> None:
    # Procedure 0: tangent circles (singular curvature). Procedure 1: a clean crossing.
    d = np.stack([FIG41, np.array([[0.0, -100.0], [0.0, 100.0]])])
    c = np.array([[-200.0, 0.0], [100.0, 0.0]])
    ranges = np.array([[100.0, 100.0], [math.hypot(100, 100), math.hypot(100, 100)]])
    cov = laplace_covariance(residuals(c, d, 0.0, ranges), 1.0)
    assert cov.shape == (2, 2, 2)
    assert np.all(np.isinf(cov[0]))
    np.testing.assert_allclose(cov[1], np.eye(2), atol=1e-12)

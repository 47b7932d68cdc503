"""Tests for coopnav.crlb: Fisher information, smoothing and filtering bounds on the correction."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import float_tolerance

from coopnav import crlb
from coopnav.errors import ConfigError
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior, drift_matrix, range_from_theta, theta_of

SETTINGS = settings(max_examples=100, deadline=None, derandomize=True, database=None)

PRIOR = DriftPrior()
THETA = np.array([*theta_of(math.radians(2.0), 0.01), *theta_of(math.radians(-1.5), -0.015)])
N_RANGES = 200
SPEED = 1.5
FV_ORIGIN = np.array([-200.0, -300.0])
LV_ORIGIN = np.zeros(2)


def rich_tracks(n: int = N_RANGES) -> tuple[FloatArray, FloatArray, FloatArray]:
    """LV straight east; FV zig-zagging north-south behind it, so the bearing swings ~100 deg."""
    t = 10.0 * np.arange(1, n + 1, dtype=np.float64)
    lv = np.stack([np.zeros(n), SPEED * t], axis=-1)
    phase = (t / 400.0) % 1.0
    zigzag = 400.0 * (4.0 * np.abs(phase - 0.5) - 1.0)
    fv = FV_ORIGIN + np.stack([zigzag, SPEED * t], axis=-1)
    return t, np.asarray(fv, dtype=np.float64), np.asarray(lv, dtype=np.float64)


def rich_geometry(n: int = N_RANGES, sigma: float = 1.0) -> crlb.RangeGeometry:
    t, fv, lv = rich_tracks(n)
    return crlb.geometry_from_tracks(t, fv, lv, FV_ORIGIN, LV_ORIGIN, 5.0, sigma)


def empty_geometry() -> crlb.RangeGeometry:
    return crlb.RangeGeometry(np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2, 4)), np.zeros(0), np.zeros(0))


def prior_cov() -> FloatArray:
    return np.diag(np.square(PRIOR.theta_sigma))


# 1. A problem inverted by hand.


def hand_geometry() -> crlb.RangeGeometry:
    """FV parked at its DR origin (110, 0); the LV, from (0, 0), at (100, 0) then (110, -10).

    So d = (10, 0) then (0, 10): orthogonal unit directions u. With theta = 0,
    g = -(u . D_L, u x D_L) on (a_L, b_L) and zero on the FV's parameters:
    g1 = (-100, 0), g2 = (10, -110).
    """
    fv = np.array([[110.0, 0.0], [110.0, 0.0]])
    lv = np.array([[100.0, 0.0], [110.0, -10.0]])
    return crlb.geometry_from_tracks([1.0, 2.0], fv, lv, fv[0], LV_ORIGIN, 0.0, 1.0)


def test_hand_information() -> None:
    expected = np.zeros((4, 4))
    expected[:2, :2] = [[10100.0, -1100.0], [-1100.0, 12100.0]]
    j = crlb.fisher_information(np.zeros(4), hand_geometry(), None)
    np.testing.assert_allclose(j, expected, rtol=1e-12, atol=1e-9)


def test_hand_bound() -> None:
    # det = 10100 * 12100 - 1100^2 = 1.21e8; J_LL^-1 = [[12100, 1100], [1100, 10100]] / 1.21e8.
    # Query at D_L = (100, 0): M = [100 I, 0], so the bound is 1e4 J_LL^-1.
    expected = np.array([[1.0, 1.0 / 11.0], [1.0 / 11.0, 101.0 / 121.0]])
    m_query = drift_matrix([100.0, 0.0], [0.0, 0.0])
    # theta_F known: a huge precision on (a_F, b_F), which M's zero FV block then ignores.
    j = crlb.fisher_information(np.zeros(4), hand_geometry(), None) + np.diag([0.0, 0.0, 1e12, 1e12])
    np.testing.assert_allclose(crlb.bound_from_information(j, m_query), expected, rtol=1e-12)
    assert float(crlb.crlb_rmse_m(expected)) == pytest.approx(math.sqrt(1.0 + 101.0 / 121.0))
    # Without it the FV's parameters are undetermined: J is singular and the bound infinite.
    assert np.all(np.isposinf(crlb.smoothing_bound(np.zeros(4), hand_geometry(), m_query, None)))


# 2. Scaling with sigma; more ranges never hurt.


def loewner_gap(old: FloatArray, new: FloatArray) -> float:
    """Smallest eigenvalue of old - new, relative to old's size (a rank-one update leaves an exact zero)."""
    return float(np.min(np.linalg.eigvalsh(old - new))) / max(1.0, float(np.trace(old)))


def gap_tolerance(*geometries: crlb.RangeGeometry) -> float:
    """How far below zero rounding can take :func:`loewner_gap` of the bounds on two geometries.

    Each bound is an ``n``-unknown solve (its rounding ``n`` ulps times the information's
    condition, the worse of the two) mapped by two products of ``n`` terms; the two bounds'
    errors add.
    """
    infos = [crlb.fisher_information(THETA, geo, PRIOR) for geo in geometries]
    n = infos[0].shape[0]
    return 2.0 * float_tolerance(1.0, 3 * n, max(float(np.linalg.cond(info)) for info in infos))


def test_bound_scales_as_sigma_squared() -> None:
    m_query = rich_geometry().m[[0, 99, -1]]
    one = crlb.smoothing_bound(THETA, rich_geometry(sigma=1.0), m_query, None)
    two = crlb.smoothing_bound(THETA, rich_geometry(sigma=2.0), m_query, None)
    assert np.all(np.isfinite(one))
    np.testing.assert_allclose(two, 4.0 * one, rtol=1e-9)


def test_adding_a_range_decreases_the_bound() -> None:
    geo = rich_geometry()
    m_query = geo.m[[10, 60, -1]]
    for k in (1, 5, 20, 60, 150):
        old = crlb.smoothing_bound(THETA, geo.subset(slice(0, k)), m_query, PRIOR)
        new = crlb.smoothing_bound(THETA, geo.subset(slice(0, k + 1)), m_query, PRIOR)
        tol = gap_tolerance(geo.subset(slice(0, k)), geo.subset(slice(0, k + 1)))  # few ranges: worse conditioned
        for o, n in zip(old, new, strict=True):
            assert loewner_gap(o, n) >= -tol
            assert np.trace(n) < np.trace(o)


@SETTINGS
@given(
    st.tuples(st.floats(-800.0, 800.0), st.floats(-800.0, 800.0)),
    st.tuples(st.floats(-3000.0, 3000.0), st.floats(-3000.0, 3000.0)),
    st.tuples(st.floats(-3000.0, 3000.0), st.floats(-3000.0, 3000.0)),
    st.floats(-50.0, 50.0),
    st.floats(0.1, 20.0),
)
def test_any_added_range_decreases_the_bound(
    d: tuple[float, float], lv: tuple[float, float], fv: tuple[float, float], dz: float, sigma: float
) -> None:
    geo = rich_geometry(n=30)
    extra = crlb.RangeGeometry(
        np.array([geo.t[-1] + 1.0]), np.array([d]), drift_matrix(lv, fv)[None], np.array([dz]), np.array([sigma])
    )
    more = crlb.RangeGeometry(
        *(np.concatenate([getattr(geo, f), getattr(extra, f)]) for f in ("t", "d", "m", "dz", "sigma"))
    )
    old = crlb.smoothing_bound(THETA, geo, geo.m[-1], PRIOR)
    new = crlb.smoothing_bound(THETA, more, geo.m[-1], PRIOR)
    # 3.5e-13 or more for these geometries (cond 66 and up; each gap measured at most 0.3 % of its
    # bound below zero); a range that took information away is a gap of the range's own size.
    assert loewner_gap(old, new) >= -gap_tolerance(geo, more)


# 3. An efficient estimator reaches the bound.


def gauss_newton(meas: FloatArray, geo: crlb.RangeGeometry, prior_mean: FloatArray) -> FloatArray:
    """MAP estimate of theta from the ranges and a Gaussian prior, started at the prior mean."""
    p_inv = np.linalg.inv(prior_cov())
    w = 1.0 / np.square(geo.sigma)
    theta = prior_mean.copy()
    for _ in range(30):
        pred = range_from_theta(theta, geo.d, geo.m, geo.dz)
        h = pred.d_a
        a = h.T @ (w[:, None] * h) + p_inv
        b = h.T @ (w * (meas - pred.range_m)) + p_inv @ (prior_mean - theta)
        step = np.linalg.solve(a, b)
        theta = theta + step
        if np.max(np.abs(step)) < 1e-12:
            return theta
    raise AssertionError("Gauss-Newton did not converge")


def test_monte_carlo_reaches_the_bound() -> None:
    geo = rich_geometry()
    m_final = geo.m[-1]
    bound = crlb.smoothing_bound(THETA, geo, m_final, PRIOR)
    true_range = range_from_theta(THETA, geo.d, geo.m, geo.dz).range_m
    rng = np.random.default_rng(2024)
    errors = []
    for _ in range(200):
        meas = true_range + geo.sigma * rng.standard_normal(len(geo))
        # The prior is a noisy measurement of theta, as the bound's P^-1 term assumes.
        prior_mean = THETA + rng.multivariate_normal(np.zeros(4), prior_cov())
        errors.append(m_final @ (gauss_newton(meas, geo, prior_mean) - THETA))
    err = np.array(errors)
    mse = err.T @ err / len(err)
    ratio = float(np.trace(mse) / np.trace(bound))
    assert 0.75 <= ratio <= 1.25, ratio
    # And the bound is not trivially loose: it is far below the prior alone.
    assert np.trace(bound) < 1e-3 * np.trace(m_final @ prior_cov() @ m_final.T)


# 4. No ranges.


def test_no_ranges_no_prior_is_infinite() -> None:
    m_query = rich_geometry().m[[-1, 5]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cov = crlb.smoothing_bound(THETA, empty_geometry(), m_query, None)
        single = crlb.smoothing_bound(THETA, empty_geometry(), m_query[0], None)
        assert crlb.filtering_bound(THETA, empty_geometry(), None) == []
        rmse = crlb.crlb_rmse_m(cov)
    assert cov.shape == (2, 2, 2)
    assert single.shape == (2, 2)
    assert np.all(np.isposinf(cov))
    assert np.all(np.isposinf(single))
    assert np.all(np.isposinf(rmse))


def test_no_ranges_with_prior_is_the_prior_propagated() -> None:
    m_query = rich_geometry().m[[-1, 5]]
    cov = crlb.smoothing_bound(THETA, empty_geometry(), m_query, PRIOR)
    expected = m_query @ prior_cov() @ np.swapaxes(m_query, -1, -2)
    np.testing.assert_allclose(cov, expected, rtol=1e-12)
    np.testing.assert_allclose(crlb.prior_information(PRIOR), np.linalg.inv(prior_cov()), rtol=1e-12)


# 5. The filtering bound.


def test_filtering_without_walk_ends_at_the_smoothing_bound() -> None:
    geo = rich_geometry()
    filt = crlb.filtering_bound(THETA, geo, PRIOR)
    assert len(filt) == len(geo)
    np.testing.assert_allclose(filt[-1], crlb.smoothing_bound(THETA, geo, geo.m[-1], PRIOR), rtol=1e-9)
    # Every step k is the smoothing bound of the first k + 1 ranges, evaluated at range k.
    for k in (0, 3, 77):
        prefix = crlb.smoothing_bound(THETA, geo.subset(slice(0, k + 1)), geo.m[k], PRIOR)
        np.testing.assert_allclose(filt[k], prefix, rtol=1e-9)


def test_filtering_with_walk_is_never_below() -> None:
    geo = rich_geometry()
    still = crlb.filtering_bound(THETA, geo, PRIOR)
    walking = crlb.filtering_bound(THETA, geo, PRIOR, walk_per_sqrt_s=1e-5, t_prior=0.0)
    for s, w in zip(still, walking, strict=True):
        assert np.trace(w) >= np.trace(s) * (1.0 - 1e-12)
    # The walk forgets old ranges, so the final bound is clearly worse.
    assert np.trace(walking[-1]) > 1.1 * np.trace(still[-1])


def test_filtering_without_prior_is_infinite_until_determined() -> None:
    geo = rich_geometry()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        filt = crlb.filtering_bound(THETA, geo, None, walk_per_sqrt_s=1e-6)
    assert np.all(np.isposinf(filt[0]))
    assert not any(np.any(np.isnan(f)) for f in filt)
    assert np.all(np.isfinite(filt[-1]))


# 6. The Jacobian.


def test_jacobian_matches_central_differences() -> None:
    geo = rich_geometry()
    h = 1e-6
    numeric = np.zeros((len(geo), 4))
    for i in range(4):
        step = np.zeros(4)
        step[i] = h
        hi = range_from_theta(THETA + step, geo.d, geo.m, geo.dz).range_m
        lo = range_from_theta(THETA - step, geo.d, geo.m, geo.dz).range_m
        numeric[:, i] = (hi - lo) / (2.0 * h)
    analytic = crlb.range_jacobians(THETA, geo)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * float(np.max(np.abs(numeric))))
    expected_j = numeric.T @ numeric  # sigma = 1
    np.testing.assert_allclose(crlb.fisher_information(THETA, geo, None), expected_j, rtol=1e-6)


# Inputs and the track convenience.


def test_bound_from_tracks_matches_the_pieces() -> None:
    t, fv, lv = rich_tracks(50)
    out = crlb.bound_from_tracks(t, fv, lv, FV_ORIGIN, LV_ORIGIN, 5.0, 1.0, THETA, PRIOR)
    geo = rich_geometry(50)
    np.testing.assert_allclose(out.geometry.m, geo.m)
    np.testing.assert_allclose(out.geometry.d, fv - lv)
    assert out.smoothing.shape == out.filtering.shape == (50, 2, 2)
    np.testing.assert_allclose(out.smoothing, crlb.smoothing_bound(THETA, geo, geo.m, PRIOR), rtol=1e-12)
    np.testing.assert_allclose(out.filtering[-1], out.smoothing[-1], rtol=1e-9)
    # A smoother never does worse than a filter at the same time.
    assert np.all(np.trace(out.smoothing, axis1=1, axis2=2) <= np.trace(out.filtering, axis1=1, axis2=2) + 1e-12)


def test_geometry_is_read_only() -> None:
    geo = rich_geometry(3)
    with pytest.raises(ValueError, match="read-only"):
        geo.d[0, 0] = 1.0


def test_bad_inputs_are_rejected() -> None:
    geo = rich_geometry(3)
    with pytest.raises(ConfigError, match=r"RangeGeometry\.d has shape"):
        crlb.RangeGeometry(geo.t, geo.d[:2], geo.m, geo.dz, geo.sigma)
    with pytest.raises(ConfigError, match="sigma"):
        crlb.RangeGeometry(geo.t, geo.d, geo.m, geo.dz, np.array([1.0, 0.0, 1.0]))
    with pytest.raises(ConfigError, match="non-finite"):
        crlb.RangeGeometry(geo.t, geo.d, geo.m, np.array([0.0, math.nan, 0.0]), geo.sigma)
    with pytest.raises(ConfigError, match="theta_true"):
        crlb.fisher_information(THETA[:3], geo, None)
    with pytest.raises(ConfigError, match="non-decreasing"):
        crlb.filtering_bound(THETA, geo.subset([2, 0, 1]), PRIOR)
    with pytest.raises(ConfigError, match="non-decreasing"):
        crlb.filtering_bound(THETA, geo, PRIOR, t_prior=geo.t[0] + 1.0)
    with pytest.raises(ConfigError, match="walk_per_sqrt_s"):
        crlb.filtering_bound(THETA, geo, PRIOR, walk_per_sqrt_s=-1.0)
    with pytest.raises(ConfigError, match="m_query"):
        crlb.smoothing_bound(THETA, geo, np.zeros((4, 2)), PRIOR)

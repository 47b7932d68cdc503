"""Tests for coopnav.models.drift's offset-drift state: its map, exact rigid moves, the gauge, the Jacobian."""

from __future__ import annotations

import math

import numpy as np

from coopnav.models.drift import (
    compose_rigid,
    drift_matrix,
    gauge_direction,
    offset_drift_matrix,
    range_from_theta,
    turn_gauge,
)

RNG = np.random.default_rng(11)
LV_O, FV_O = np.array([12.0, -30.0]), np.array([-5.0, 4.0])


def corrected_lv(x: np.ndarray, lv: np.ndarray, fv: np.ndarray) -> np.ndarray:
    """LV DR positions plus the state's correction (c = G x)."""
    g = offset_drift_matrix(lv - LV_O, fv - FV_O)
    return np.asarray(lv + np.einsum("tij,j->ti", g, x))


def test_offset_drift_matrix_is_offset_plus_drift() -> None:
    lv, fv = RNG.normal(0, 100, (5, 2)), RNG.normal(0, 100, (5, 2))
    x = RNG.normal(0, 0.05, 6)
    g = offset_drift_matrix(lv, fv)
    assert g.shape == (5, 2, 6)
    np.testing.assert_allclose(
        np.einsum("tij,j->ti", g, x), x[:2] + np.einsum("tij,j->ti", drift_matrix(lv, fv), x[2:])
    )


def test_compose_rigid_moves_the_corrected_track_exactly() -> None:
    lv, fv = LV_O + RNG.normal(0, 200, (7, 2)), FV_O + RNG.normal(0, 200, (7, 2))
    x = RNG.normal(0, 0.05, 6)
    shift, phi, pivot = np.array([40.0, -25.0]), 0.7, np.array([3.0, 9.0])
    q = corrected_lv(x, lv, fv)
    c, s = math.cos(phi), math.sin(phi)
    moved = pivot + shift + (q - pivot) @ np.array([[c, -s], [s, c]]).T
    np.testing.assert_allclose(corrected_lv(compose_rigid(x, shift, phi, pivot, LV_O), lv, fv), moved, atol=1e-9)


def test_the_gauge_leaves_every_range_unchanged() -> None:
    lv, fv = LV_O + RNG.normal(0, 200, (7, 2)), FV_O + RNG.normal(0, 200, (7, 2))
    x = RNG.normal(0, 0.05, 6)
    g = offset_drift_matrix(lv - LV_O, fv - FV_O)
    d = fv - lv
    turned = turn_gauge(x, 0.3, LV_O, FV_O)
    np.testing.assert_allclose(range_from_theta(turned, d, g, 5.0).range_m, range_from_theta(x, d, g, 5.0).range_m)
    step = 1e-6
    numeric = (turn_gauge(x, step, LV_O, FV_O) - turn_gauge(x, -step, LV_O, FV_O)) / (2 * step)
    np.testing.assert_allclose(gauge_direction(x, LV_O, FV_O), numeric, rtol=1e-6, atol=1e-8)
    jac = range_from_theta(x, d, g, 5.0).d_a
    np.testing.assert_allclose(jac @ gauge_direction(x, LV_O, FV_O), 0.0, atol=1e-9)


def test_range_jacobian_matches_central_difference() -> None:
    lv, fv = RNG.normal(0, 100, 2), RNG.normal(0, 100, 2)
    g = offset_drift_matrix(lv - LV_O, fv - FV_O)
    x = RNG.normal(0, 0.05, 6)
    step = 1e-6
    d = fv - lv
    numeric = [(range_from_theta(x + step * e, d, g, 3.0).range_m - range_from_theta(x - step * e, d, g, 3.0).range_m)
               / (2 * step) for e in np.eye(6)]  # fmt: skip
    np.testing.assert_allclose(range_from_theta(x, fv - lv, g, 3.0).d_a, numeric, rtol=1e-6, atol=1e-7)

"""Tests for coopnav.estimators.ekf.model.gauge_floored: no more known along the gauge than the prior says.

The matrices are the drift model's: a six-state prior with the default sigmas
(origins 100 m, compass 3 deg, scale 0.2 %) and ranges whose Jacobians, taken at
earlier states, are not orthogonal to the current gauge.
"""

from __future__ import annotations

import math

import numpy as np
from tolerances import float_tolerance

from coopnav.estimators.ekf import EkfConfig
from coopnav.estimators.ekf.config import prior_covariance
from coopnav.estimators.ekf.model import gauge_floored
from coopnav.frames import FloatArray
from coopnav.models.drift import gauge_direction

RANGE_SIGMA_M = 0.5
RANGES = 40
GAUGE_PART = 0.1
#: The operations on the longest path: two 6x6 solves (n^3 / 3 each) and the rank-one sum.
N_OPS = 2 * 6**3


def case(seed: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A prior, a posterior whose ranges saw a little along the gauge, and the gauge (unit)."""
    rng = np.random.default_rng(seed)
    p0 = prior_covariance(EkfConfig())
    x = np.array([120.0, -80.0, 0.002, 0.05, -0.001, -0.03])
    n = gauge_direction(x, np.array([300.0, 50.0]), np.zeros(2))
    n = n / np.linalg.norm(n)
    # Jacobians of ranges 100-1000 m long: unit in c, times the DR displacement (m) in theta.
    h = rng.normal(size=(RANGES, 6)) * np.array([1.0, 1.0, 500.0, 500.0, 500.0, 500.0])
    # Orthogonal to the gauge but for 0.1 of its unit (linearised elsewhere): 40 such ranges know
    # 40 * 0.1^2 / 0.5^2 = 1.6 along it, against the prior's 0.009 (its compass-bias sigmas).
    h = h - np.outer(h @ n, n) + GAUGE_PART * n
    y = np.linalg.inv(p0) + h.T @ h / RANGE_SIGMA_M**2
    return p0, np.linalg.inv(y), n


def information_along(p: FloatArray, n: FloatArray) -> float:
    return float(n @ np.linalg.solve(p, n))


def test_the_information_along_the_gauge_becomes_the_priors() -> None:
    p0, p, n = case(0)
    q0 = information_along(p0, n)
    assert information_along(p, n) > 10.0 * q0  # the case does what it is for
    floored = gauge_floored(p, n, p0)
    tol = float_tolerance(q0, N_OPS, float(np.linalg.cond(floored)))
    assert abs(information_along(floored, n) - q0) <= tol


def test_only_the_gauge_grows_and_a_range_orthogonal_to_it_keeps_its_gain() -> None:
    p0, p, n = case(1)
    floored = gauge_floored(p, n, p0)
    grown = floored - p
    w = np.linalg.eigvalsh(grown)
    scale = float(np.max(np.abs(grown)))
    tol = float_tolerance(scale, N_OPS)
    assert w[-1] > 0.0
    assert np.all(np.abs(w[:-1]) <= tol)  # rank one
    assert abs(float(n @ grown @ n) - w[-1]) <= tol  # along n
    h = np.array([0.3, -0.9, 200.0, -50.0, 10.0, 400.0])
    h = h - (h @ n) * n
    gain_scale = float(np.max(np.abs(p))) * float(np.max(np.abs(h)))
    np.testing.assert_allclose(floored @ h, p @ h, rtol=0.0, atol=float_tolerance(gain_scale, N_OPS))


def test_the_gauges_scale_does_not_matter() -> None:
    p0, p, n = case(2)
    one, ten = gauge_floored(p, n, p0), gauge_floored(p, 10.0 * n, p0)
    np.testing.assert_allclose(ten, one, rtol=0.0, atol=float_tolerance(float(np.max(np.abs(one))), N_OPS))


def test_a_covariance_within_the_priors_information_is_returned_as_it_is() -> None:
    p0, _, n = case(3)
    assert gauge_floored(p0, n, p0) is p0
    wider = 4.0 * p0
    assert gauge_floored(wider, n, p0) is wider


def test_a_non_finite_gauge_changes_nothing() -> None:
    p0, p, _ = case(4)
    assert gauge_floored(p, np.full(6, math.nan), p0) is p

"""Tests for the EKF's gauge: the ranges' information along it is taken out, the rest kept."""

from __future__ import annotations

import numpy as np
from test_ekf import WIDE, Scenario, build
from tolerances import float_tolerance

from coopnav.estimators.ekf import EkfConfig, EkfEstimator
from coopnav.estimators.ekf.config import prior_covariance
from coopnav.estimators.ekf.model import without_gauge_information
from coopnav.frames import FloatArray

DIM = 6


def _spd(rng: np.random.Generator, scale: float) -> FloatArray:
    a = rng.standard_normal((DIM, DIM)) * scale
    return np.asarray(a @ a.T + np.eye(DIM) * scale**2, dtype=np.float64)


def test_the_data_lose_the_gauge_and_keep_everything_across_it() -> None:
    rng = np.random.default_rng(12)
    y0 = _spd(rng, 1.0)
    data = _spd(rng, 30.0)  # precise ranges: information far above the prior's
    draw = rng.standard_normal(DIM)
    n: FloatArray = draw / float(np.linalg.norm(draw))
    p: FloatArray = np.asarray(np.linalg.inv(y0 + data), dtype=np.float64)
    fixed = without_gauge_information(p, n, y0)
    left = np.linalg.inv(fixed) - y0
    pi = np.eye(DIM) - np.outer(n, n)
    cond = float(np.linalg.cond(y0 + data))
    tol = float_tolerance(float(np.max(np.abs(data))), DIM**3, cond)
    # Nothing along the gauge nor coupling it to the rest ...
    np.testing.assert_allclose(left @ n, np.zeros(DIM), atol=tol)
    # ... and across it the ranges' information as it was.
    np.testing.assert_allclose(pi @ left @ pi, pi @ data @ pi, atol=tol)
    # Along the gauge only the prior's variance is left: larger than the data had made it.
    assert float(n @ fixed @ n) > float(n @ p @ n)


def test_the_filter_keeps_no_range_information_along_its_gauge() -> None:
    # test_ekf's case of 5 cm ranges with the biases 2-3 sigma out in the prior (NEES 21.5 before).
    mission = build(Scenario(lv_bias_deg=6.0, fv_bias_deg=-8.0, sigma_m=0.05))
    cfg = EkfConfig(prior=WIDE)
    ekf = EkfEstimator(cfg)
    for msg in mission.stream:
        ekf.add(msg)
    y0 = np.linalg.inv(prior_covariance(cfg))
    gauge = ekf._gauge_at(ekf.state)
    assert gauge is not None
    y = np.linalg.inv(ekf.state_covariance)
    along = float(gauge @ (y - y0) @ gauge)
    # Relative to the ranges' information in all: zero but for the rounding of the inversions.
    total = float(np.trace(y - y0))
    assert abs(along) <= float_tolerance(total, DIM**3, float(np.linalg.cond(y)))

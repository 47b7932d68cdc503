"""Tests for coopnav.estimators.beacon_fix: a robust position fix from beacon ranges along DR."""

from __future__ import annotations

import numpy as np
import pytest
from tolerances import solver_tolerance

from coopnav.estimators.beacon_fix import COST_TOL, robust_fix

BEACONS = np.array([[0.0, 0.0], [200.0, 0.0], [0.0, 200.0], [200.0, 200.0]])


def stretch(p: np.ndarray, n: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n ranges to the beacons in turn while the vehicle runs east at 1.5 m/s to ``p``."""
    beacons = BEACONS[np.arange(n) % len(BEACONS)]
    offsets = np.stack([np.zeros(n), -1.5 * np.arange(n)[::-1] * 5.0], axis=-1)  # from the newest
    ranges = np.hypot(*(p + offsets - beacons).T)
    return beacons, offsets, ranges


def test_exact_ranges_give_the_position() -> None:
    p = np.array([120.0, 70.0])
    beacons, offsets, ranges = stretch(p)
    fix = robust_fix(beacons, offsets, ranges, np.full(len(ranges), 0.1))
    assert fix is not None
    # Exact ranges: the Gauss-Newton stopping rule's error, COST_TOL of a chi-square cost of at
    # least 1, so within the fix's sigma * sqrt(COST_TOL) (``tolerances``; the cost is twice GTSAM's).
    sigma = float(np.sqrt(np.linalg.eigvalsh(fix.covariance).max()))
    tol = solver_tolerance(sigma, max(fix.cost, 1.0) / 2.0, COST_TOL)
    np.testing.assert_allclose(fix.position, p, rtol=0.0, atol=tol)
    assert fix.inliers == len(ranges)


def test_a_gross_outlier_does_not_move_the_fix() -> None:
    p = np.array([60.0, 150.0])
    beacons, offsets, ranges = stretch(p)
    ranges[3] += 500.0
    sigma = np.full(len(ranges), 0.5)
    fix = robust_fix(beacons, offsets, ranges, sigma)
    assert fix is not None
    err = fix.position - p
    assert float(err @ np.linalg.solve(fix.covariance, err)) < -2.0 * np.log(1e-3)  # chi-square(2) 99.9 %
    assert fix.inliers == len(ranges) - 1


@pytest.mark.parametrize("n", [0, 2])
def test_too_few_ranges_give_no_fix(n: int) -> None:
    beacons, offsets, ranges = stretch(np.array([10.0, 10.0]), n=max(n, 1))
    assert robust_fix(beacons[:n], offsets[:n], ranges[:n], np.full(n, 1.0)) is None

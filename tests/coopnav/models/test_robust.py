"""Tests for coopnav.models.robust: the Cauchy cost and its IRLS weight."""

from __future__ import annotations

import numpy as np
import pytest

from coopnav.models.robust import CAUCHY_K, cauchy


def test_small_residuals_cost_their_square_with_full_weight() -> None:
    cost, weight = cauchy(np.array([0.0, 1e-4]))
    np.testing.assert_allclose(cost, [0.0, 1e-8], rtol=1e-8)
    np.testing.assert_allclose(weight, 1.0, rtol=1e-8)


@pytest.mark.parametrize("x", [0.3, 2.0, 40.0])
def test_the_weight_is_the_cost_derivative_over_twice_the_residual(x: float) -> None:
    h = 1e-6 * x  # central difference: error O(h^2) on a smooth function of scale 1
    slope = (cauchy(x + h)[0] - cauchy(x - h)[0]) / (2.0 * h)
    assert float(cauchy(x)[1]) == pytest.approx(float(slope) / (2.0 * x), rel=1e-7)


def test_a_gross_outlier_costs_a_logarithm() -> None:
    cost, weight = cauchy(1e4)
    assert float(cost) == pytest.approx(CAUCHY_K**2 * np.log1p((1e4 / CAUCHY_K) ** 2), rel=1e-15)
    assert float(weight) < 1e-7

"""Tests for coopnav.estimators.placement: the statistics a window judges a state by."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_hypotheses import CONFIG, PRIOR, circling_window

from coopnav.estimators.hypotheses import initialise
from coopnav.estimators.placement import variance_factor_bound


@pytest.mark.parametrize("n", [6, 7, 40, 41])
def test_the_variance_factor_bound_holds_under_the_stated_noise(n: int) -> None:
    """Simulated MAD factors exceed their 99 % bound at most 1 % of the time, and not far below it.

    The bound is an order statistic's, so it is conservative for even ``n`` (the median is
    the mean of two order statistics) and exact for odd ``n``. Over 20,000 draws a binomial
    count at 1 % has a sigma of 0.07 %: 4 sigma above 1 % would be a wrong bound.
    """
    draws = 20_000
    x = np.random.default_rng(n).standard_normal((draws, n))
    factors = np.maximum(1.0, (1.4826 * np.median(np.abs(x), axis=1)) ** 2 * n / (n - 3))
    exceeded = float(np.mean(factors > variance_factor_bound(n, 0.99)))
    four_sigma = 4.0 * math.sqrt(0.01 * 0.99 / draws)
    assert exceeded < 0.01 + four_sigma
    if n % 2:
        assert exceeded > 0.01 - four_sigma


def test_the_unmoved_minimum_is_the_windows_own_placement_only() -> None:
    at_truth = initialise(circling_window(np.zeros(2), 0.0), PRIOR, CONFIG)
    assert at_truth.unmoved() == 0
    # 50 m away: no minimum is the window's own placement, so every one is another branch.
    shifted = initialise(circling_window(np.array([50.0, 0.0]), 0.0), PRIOR, CONFIG)
    assert shifted.unmoved() is None

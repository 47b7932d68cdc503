"""coopnav.consistency: NEES, the 95 % ellipse's coverage and the chi-square interval of a mean NEES."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopnav.consistency import Consistency, ellipse_coverage, ellipse_quantile, mean_nees_interval, nees
from coopnav.errors import ConfigError
from coopnav.messages import RelativeEstimate

#: A correlated, unequal covariance (m^2): the ellipse test must not assume a circle.
COV = np.array([[4.0, 1.5], [1.5, 1.0]])


def _estimates(n: int, cov_claimed: np.ndarray, seed: int) -> list[float]:
    """NEES of ``n`` estimates whose errors are drawn from :data:`COV` and whose covariance says ``cov_claimed``."""
    rng = np.random.default_rng(seed)
    errors = rng.multivariate_normal(np.zeros(2), COV, size=n)
    flat = (float(cov_claimed[0, 0]), float(cov_claimed[0, 1]), float(cov_claimed[1, 0]), float(cov_claimed[1, 1]))
    return [nees(RelativeEstimate(0.0, float(e[0]), float(e[1]), flat), (0.0, 0.0)) for e in errors]


def _binomial_tolerance(p: float, n: int, sigmas: float = 4.0) -> float:
    """``sigmas`` standard deviations of a fraction of ``n`` Bernoulli(p) trials (4: a false alarm in 16,000)."""
    return sigmas * math.sqrt(p * (1.0 - p) / n)


def test_the_95_ellipse_is_the_chi_square_2_quantile() -> None:
    # Chi-square(2) is exponential with mean 2: P(X <= q) = 1 - exp(-q / 2) = 0.95 at q = -2 ln 0.05.
    assert ellipse_quantile() == pytest.approx(5.991464547107979, rel=1e-12)
    assert ellipse_quantile(0.5) == pytest.approx(2.0 * math.log(2.0), rel=1e-12)


def test_errors_drawn_from_the_stated_covariance_are_covered_95_percent() -> None:
    n = 20_000
    got = ellipse_coverage(_estimates(n, COV, seed=1))
    # The count inside is binomial(n, 0.95): 4 sigma of the fraction is 0.0062 at n = 20,000.
    assert abs(got - 0.95) < _binomial_tolerance(0.95, n)


def test_a_covariance_four_times_too_small_covers_half() -> None:
    n = 20_000
    got = ellipse_coverage(_estimates(n, COV / 4.0, seed=2))
    # NEES is then 4 x chi-square(2): inside when chi-square(2) <= q / 4, i.e. 1 - 0.05^(1/4) = 0.527.
    expected = 1.0 - 0.05**0.25
    assert expected == pytest.approx(0.5271, abs=1e-4)
    assert abs(got - expected) < _binomial_tolerance(expected, n)


def test_a_singular_covariance_that_misses_counts_outside_and_nan_is_refused() -> None:
    assert ellipse_coverage([1.0, math.inf, 3.0, 7.0]) == 0.5
    with pytest.raises(ConfigError, match="1 NaN"):
        ellipse_coverage([1.0, math.nan])
    with pytest.raises(ConfigError, match="0 NEES values"):
        ellipse_coverage([])


def test_the_interval_of_one_nees_is_the_exponential_law_s_quantiles() -> None:
    low, high = mean_nees_interval(1)
    # P(X <= x) = 1 - exp(-x / 2): the 2.5 % and 97.5 % points are -2 ln 0.975 and -2 ln 0.025.
    assert low == pytest.approx(-2.0 * math.log(0.975), rel=1e-10)
    assert high == pytest.approx(-2.0 * math.log(0.025), rel=1e-10)


def test_the_interval_of_many_narrows_to_the_normal_one_about_2() -> None:
    n = 10_000
    low, high = mean_nees_interval(n)
    # A NEES has mean 2 and variance 4, so the mean of n has sd 2 / sqrt(n) = 0.02: 2 -/+ 1.96 x 0.02,
    # up to the chi-square's skew, which is a few 1e-4 here.
    assert low == pytest.approx(2.0 - 1.96 * 0.02, abs=1e-3)
    assert high == pytest.approx(2.0 + 1.96 * 0.02, abs=1e-3)


def test_the_mean_of_ten_honest_nees_falls_inside_its_interval_95_percent_of_the_time() -> None:
    trials, n = 4_000, 10
    rng = np.random.default_rng(3)
    means = rng.chisquare(2, size=(trials, n)).mean(axis=1)
    low, high = mean_nees_interval(n)
    inside = float(np.mean((means >= low) & (means <= high)))
    assert abs(inside - 0.95) < _binomial_tolerance(0.95, trials)


def test_consistency_summarises_mean_interval_and_coverage() -> None:
    honest = Consistency.of(_estimates(400, COV, seed=4))
    assert honest.n == 400
    assert honest.consistent
    # With 4 x too small a covariance the mean is about 8, far above the interval's top (about 2.28 at n = 400).
    bad = Consistency.of(_estimates(400, COV / 4.0, seed=4))
    assert bad.mean_nees == pytest.approx(4.0 * honest.mean_nees, rel=1e-12)
    assert bad.interval == honest.interval
    assert bad.interval[1] < 2.3
    assert bad.mean_nees > 7.0
    assert not bad.consistent
    fields = honest.as_dict("final_")
    assert list(fields) == ["final_n", "final_nees_mean", "final_nees_interval", "final_coverage_95",
                            "final_consistent"]  # fmt: skip
    assert fields["final_nees_interval"] == list(honest.interval)


def test_a_confidence_outside_0_1_is_refused() -> None:
    with pytest.raises(ConfigError, match="strictly between 0 and 1"):
        ellipse_quantile(1.0)
    with pytest.raises(ConfigError, match="at least one estimate"):
        mean_nees_interval(0)

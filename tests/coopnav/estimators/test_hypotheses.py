"""Tests for coopnav.estimators.hypotheses: the global placement search of the LV's DR track.

Windows are built here from a true relative geometry: the LV's true track, its
DR track (the truth moved by a known rigid motion, the inverse of the placement
to find) and the FV's track, with ranges from the truth.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import solver_tolerance

from coopnav.errors import EstimatorError
from coopnav.estimators.hypotheses import COST_TOL, initialise, refined
from coopnav.estimators.parts import InitConfig
from coopnav.estimators.placement import Initialisation, RangeWindow, range_cost
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior

PRIOR = DriftPrior()
CONFIG = InitConfig()
SIGMA_M = 0.01


def _rot(phi: float) -> FloatArray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def circling_window(shift: FloatArray, rotation: float, n: int = 40, sigma_m: float = SIGMA_M) -> RangeWindow:
    """The LV runs east at 1.5 m/s; the FV circles 40 m about a point beside it; ranges every 10 s, noiseless.

    The LV's DR is placed so that ``L = o + shift + R(rotation)(l - o)`` is its truth.
    """
    t = np.arange(1, n + 1) * 10.0
    w = 2.0 * math.pi / 300.0
    lv_true = np.stack([np.zeros_like(t), 1.5 * t], axis=-1)
    fv = lv_true + np.array([-60.0, -100.0]) + 40.0 * np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)
    origin = np.zeros(2)
    lv_dr = origin + (lv_true - origin - shift) @ _rot(-rotation).T
    r = np.hypot(*(lv_true - fv).T)
    return RangeWindow(fv, lv_dr, origin, r, np.full(n, sigma_m))


def placed(init: Initialisation, window: RangeWindow) -> FloatArray:
    """The best placement's LV positions in the window."""
    return np.asarray(window.lv + init.best.correction(window.lv))


@pytest.mark.parametrize("offset_m", [0.0, 5.0, 20.0, 50.0, 100.0, 200.0])
def test_noiseless_offsets_are_recovered_exactly_at_every_bearing(offset_m: float) -> None:
    rotation = math.radians(2.0)
    for bearing in np.arange(8) * (math.tau / 8):
        shift = offset_m * np.array([math.cos(bearing), math.sin(bearing)])
        window = circling_window(shift, rotation)
        init = initialise(window, PRIOR, CONFIG)
        best = init.best
        # The minimum is not the truth: the prior (zero shift and rotation) pulls it by
        # -Sigma Sigma_prior^-1 truth to first order (the range curvature's second order is
        # ~1e-14 m here), and costs the ranges that pull's chi-square. The search stops on
        # COST_TOL of its chi-square cost (at least 1), which leaves each unknown within its
        # sigma * sqrt(COST_TOL * cost) (``tolerances``: the cost is twice GTSAM's): 0.2 um and
        # 0.3 nrad, against pulls of 0.05-1.8 um and 0.2-3 nrad (measured: equal to 3 digits).
        truth = np.array([*shift, rotation])
        prior_sigmas = np.array([PRIOR.offset_sigma_m, PRIOR.offset_sigma_m, PRIOR.heading_offset_sigma])
        pull = best.covariance @ (truth / prior_sigmas**2)
        tol = [solver_tolerance(s, max(best.cost, 1.0) / 2.0, COST_TOL) for s in np.sqrt(np.diag(best.covariance))]
        where = f"offset {offset_m} m at {bearing:.2f} rad"
        np.testing.assert_allclose(best.shift, shift - pull[:2], rtol=0.0, atol=max(tol[:2]), err_msg=where)
        assert best.rotation == pytest.approx(rotation - pull[2], abs=tol[2]), where
        pull_cost = float(pull @ np.linalg.solve(best.covariance, pull))
        assert range_cost(window, best.correction(window.lv)) <= pull_cost + COST_TOL * max(best.cost, 1.0), where
        assert not init.alternatives(CONFIG.ambiguity_probability)
        assert init.variance_factor == 1.0


def test_a_straight_relative_run_finds_the_mirror_pair() -> None:
    # The LV holds station at its DR origin; the FV runs a straight line past it. The ranges fix the
    # LV only up to its mirror image across the FV's line, and the prior (centred on the DR origin,
    # which lies on that line) cannot tell them apart.
    n = 30
    t = np.arange(n) * 10.0
    fv = np.stack([np.full_like(t, 30.0), -150.0 + t], axis=-1)  # east along the line n = 30 m
    origin = np.array([30.0, 0.0])  # on the FV's line
    lv_true = origin + np.array([40.0, 0.0])  # 40 m off the line
    mirror = origin - np.array([40.0, 0.0])
    lv_dr = np.tile(origin, (n, 1))
    r = np.hypot(*(lv_true - fv).T)
    window = RangeWindow(fv, lv_dr, origin, r, np.full(n, 0.5))
    init = initialise(window, PRIOR, CONFIG)
    alternatives = init.alternatives(CONFIG.ambiguity_probability)
    assert len(alternatives) == 1
    found = sorted([tuple(np.round(h.shift + origin, 3)) for h in (init.best, alternatives[0])])
    np.testing.assert_allclose(found, sorted([tuple(mirror), tuple(lv_true)]), atol=0.05)
    assert init.weights[0] == pytest.approx(0.5, abs=0.05)
    spread = init.spread(origin, CONFIG.ambiguity_probability)
    assert float(np.max(np.linalg.eigvalsh(spread))) > 30.0**2  # the pair's 80 m apart: an honest spread


def test_refining_a_search_on_a_grown_window_reaches_the_grown_windows_minimum() -> None:
    """The held start's per-range update: the last search's placements refined, no grid, find the new best."""
    shift, rotation = np.array([30.0, -20.0]), math.radians(3.0)
    sigma = 0.5  # noisy ranges: two more move the minimum by centimetres, far beyond the stop
    noise = sigma * np.random.default_rng(5).standard_normal(12)
    full = circling_window(shift, rotation, n=12, sigma_m=sigma)
    grown = RangeWindow(full.fv, full.lv, full.origin, full.range_m + noise, full.sigma_m)
    small = RangeWindow(grown.fv[:10], grown.lv[:10], grown.origin, grown.range_m[:10], grown.sigma_m[:10])
    searched = initialise(grown, PRIOR, CONFIG)
    assert np.linalg.norm(initialise(small, PRIOR, CONFIG).best.shift - searched.best.shift) > 1e-3
    got = refined(grown, PRIOR, initialise(small, PRIOR, CONFIG))
    # Two runs of the same stopping rule from different starts: each within its stop of the minimum.
    sig = np.sqrt(np.diag(searched.best.covariance))
    tol = [solver_tolerance(x, max(searched.best.cost, 1.0) / 2.0, COST_TOL, solutions=2) for x in sig]
    np.testing.assert_allclose(got.best.shift, searched.best.shift, rtol=0.0, atol=max(tol[:2]))
    assert got.best.rotation == pytest.approx(searched.best.rotation, abs=tol[2])
    assert got.ranges == 12
    with pytest.raises(EstimatorError, match="wait for more"):
        refined(circling_window(shift, rotation, n=2), PRIOR, got)


def test_a_15_km_outlier_is_tolerated() -> None:
    shift, rotation = np.array([30.0, -40.0]), math.radians(-3.0)
    window = circling_window(shift, rotation, sigma_m=0.1)
    r = window.range_m.copy()
    r[0] = 15_000.0
    spoiled = RangeWindow(window.fv, window.lv, window.origin, r, window.sigma_m)
    init = initialise(spoiled, PRIOR, CONFIG)
    np.testing.assert_allclose(init.best.shift, shift, atol=0.01)
    assert init.best.rotation == pytest.approx(rotation, abs=1e-4)
    residuals = spoiled.range_m - np.hypot(*(placed(init, spoiled) - spoiled.fv).T)
    assert abs(residuals[0]) > 14_000.0  # the outlier is left out, not fitted
    np.testing.assert_allclose(residuals[1:], 0.0, atol=0.01)


@pytest.mark.parametrize("n", [0, 1, 2])
def test_fewer_than_three_ranges_cannot_place_a_track(n: int) -> None:
    window = circling_window(np.zeros(2), 0.0, n=max(n, 1))
    short = RangeWindow(window.fv[:n], window.lv[:n], window.origin, window.range_m[:n], window.sigma_m[:n])
    with pytest.raises(EstimatorError, match=rf"initialise: {n} ranges cannot place a track \(3 unknowns\)"):
        initialise(short, PRIOR, CONFIG)


def test_a_whole_turn_of_heading_is_searched_when_the_prior_is_loose() -> None:
    # A 150 deg relative heading: far outside the default prior's span, inside a 60 deg-sigma one's.
    shift, rotation = np.array([-20.0, 10.0]), math.radians(150.0)
    window = circling_window(shift, rotation)
    init = initialise(window, DriftPrior(compass_bias_sigma_deg=60.0), CONFIG)
    np.testing.assert_allclose(init.best.shift, shift, atol=1e-3)
    assert math.remainder(init.best.rotation - rotation, math.tau) == pytest.approx(0.0, abs=1e-5)


def test_the_prior_pulls_a_poorly_seen_placement_towards_zero() -> None:
    # Six ranges from a short arc: the data alone leave the placement loose. The MAP lies between the
    # data's fit and the prior's zero, never beyond the data's fit (the prior's gradient points home).
    window = circling_window(np.array([40.0, 0.0]), 0.0, n=6, sigma_m=2.0)
    tight = initialise(window, DriftPrior(offset_sigma_m=10.0), CONFIG)
    loose = initialise(window, DriftPrior(offset_sigma_m=1000.0), CONFIG)
    assert float(np.linalg.norm(tight.best.shift)) < float(np.linalg.norm(loose.best.shift))

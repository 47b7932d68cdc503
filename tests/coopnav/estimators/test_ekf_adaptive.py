"""The EKF's range sigma from its checks' windows (coopnav.estimators.ekf.adaptive)."""

from __future__ import annotations

import numpy as np
import pytest

from coopnav.estimators.ekf.adaptive import RangeNoise, window_factor
from coopnav.estimators.ekf.consistency import INCONSISTENT_P
from coopnav.estimators.parts import Gate
from coopnav.estimators.placement import RangeWindow, mad_factor, variance_factor_bound

N = 40
GATE = Gate().threshold
STATED_M = 0.5


def window(noise_m: float, seed: int = 0) -> RangeWindow:
    """``N`` ranges from an FV on a circle to an LV at the origin, with Gaussian noise, positions exact."""
    rng = np.random.default_rng(seed)
    a = np.linspace(0.0, 2.0 * np.pi, N, endpoint=False)
    fv = 100.0 * np.stack([np.cos(a), np.sin(a)], axis=-1)
    lv = np.zeros((N, 2))
    r = 100.0 + noise_m * rng.standard_normal(N)
    return RangeWindow(fv, lv, np.zeros(2), r, np.full(N, STATED_M))


def test_window_factor_is_the_variance_ratio_within_its_own_spread() -> None:
    bound = variance_factor_bound(N, 1.0 - INCONSISTENT_P)
    stated = np.full(N, STATED_M)
    for seed in range(5):
        assert window_factor(window(STATED_M, seed), stated, GATE) <= bound
        assert 100.0 / bound <= window_factor(window(10.0 * STATED_M, seed), stated, GATE) <= 100.0 * bound
    assert window_factor(window(0.0), stated, GATE) == 0.0


def test_the_factor_moves_only_on_a_window_the_current_one_cannot_explain() -> None:
    bound = variance_factor_bound(N, 1.0 - INCONSISTENT_P)
    noise = RangeNoise()
    assert not noise.decide(0.9 * bound, N)  # an honest window's spread
    assert noise.factor == 1.0
    assert noise.decide(100.0, N)
    assert noise.factor == 100.0
    assert not noise.decide(100.0 / (0.9 * bound), N)  # the same noise, sampled low
    assert noise.factor == 100.0
    assert noise.decide(0.2, N)  # the stated sigma was right after all: back to it, never below
    assert noise.factor == 1.0
    assert not noise.decide(float("nan"), N)
    assert noise.changes == 2


@pytest.mark.parametrize("spurious", [0.2, 0.4])
def test_spurious_ranges_do_not_widen_the_sigma(spurious: float) -> None:
    # Alone, the median would move to the 0.5 / (1 - spurious) quantile of the good ranges' |x|:
    # 1.7 times the variance at a fifth spurious, 3.5 times at two fifths. Trimmed by the gate, the
    # factor stays inside an honest window's spread.
    w = window(STATED_M, seed=3)
    r = w.range_m.copy()
    r[: int(spurious * N)] += 50.0
    stated = np.full(N, STATED_M)
    got = window_factor(RangeWindow(w.fv, w.lv, w.origin, r, w.sigma_m), stated, GATE)
    median_only = mad_factor(float(np.median(np.abs(r - 100.0))) / STATED_M, N)
    assert median_only > 1.5
    assert got <= variance_factor_bound(N, 1.0 - INCONSISTENT_P)

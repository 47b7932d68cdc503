"""Tests for coopnav.estimators.ekf.horizon: folding the oldest range keeps the window's batch answer."""

from __future__ import annotations

import math

import numpy as np
from test_ekf import CHI2_2_999, WIDE, Scenario, run

from coopnav.estimators.ekf import EkfConfig
from coopnav.estimators.ekf.horizon import Horizon
from coopnav.estimators.ekf.window import Seen, fit_window
from coopnav.estimators.inputs import RangeObs
from coopnav.estimators.track import DrPose
from coopnav.eval import nees
from coopnav.frames import FloatArray
from coopnav.messages import RangeMeasurement

TRUE_C = np.array([3.0, -4.0])
RADIUS_M = 200.0
SIGMA_M = 0.5
PRIOR_SIGMA_M = 100.0
N_RANGES = 12


def no_noise(t0: float, t1: float) -> FloatArray:
    return np.zeros((2, 2))


def no_gauge(x: FloatArray) -> FloatArray | None:
    return None


def offset_ranges(seed: int, noise_m: float) -> list[Seen]:
    """The offset model's ranges (``c = x``): the FV around the LV at 200 m, ranges stated at 0.5 m."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(N_RANGES):
        t = float(k + 1)
        bearing = 2.0 * math.pi * k / N_RANGES * 1.7  # not a closed circle: the geometry changes range by range
        fv = RADIUS_M * np.array([math.cos(bearing), math.sin(bearing)])
        truth = float(np.linalg.norm(fv - TRUE_C)) + noise_m * rng.standard_normal()
        fv_pose, lv_pose = DrPose(t, fv[0], fv[1], 0.0, 0.0, 0.0), DrPose(t, 0.0, 0.0, 0.0, 0.0, 0.0)
        obs = RangeObs(t, fv_pose, lv_pose, truth, truth, SIGMA_M, 0.0)
        out.append(Seen(RangeMeasurement(t, "fv", "lv", truth, SIGMA_M), obs, np.eye(2), SIGMA_M))
    return out


def test_a_short_horizon_gives_the_whole_windows_fit() -> None:
    # A horizon of 3 folds 9 of the 12 ranges into its anchor, each linearised once at the estimate
    # of its time; the whole-window fit relinearises all 12 at the end. They differ only by how far
    # those linearisation points lie from the final estimate (delta): the Jacobian's direction turns by
    # delta / R, so each folded range's information and pull are off by that fraction. Exact ranges:
    # the window's Cauchy weights are then 1 at the fit, as the fold's linear update has them.
    items = offset_ranges(seed=3, noise_m=0.0)
    prior = np.eye(2) * PRIOR_SIGMA_M**2
    x0 = np.array([10.0, 10.0])
    short = Horizon(3)
    short.reset(np.zeros(2), prior, 0.0, [])
    x, states = x0, []
    for s in items:
        states.append(x)
        x, p = short.update(s, x, no_noise, no_gauge)
    full, full_p, _ = fit_window(x0, items, prior)
    assert short.folded == N_RANGES - 3
    delta = max(float(np.linalg.norm(s - full)) for s in states[3:])
    turn = delta / RADIUS_M
    sigma = math.sqrt(float(np.max(np.linalg.eigvalsh(full_p))))
    assert float(np.linalg.norm(x - full)) <= 2.0 * turn * sigma * N_RANGES
    assert np.allclose(p, full_p, rtol=2.0 * turn * N_RANGES)
    # And the answer is the truth's within its own covariance (chi-square(2) at 0.999).
    d = x - TRUE_C
    assert float(d @ np.linalg.solve(p, d)) < CHI2_2_999


def test_a_horizon_of_one_still_finds_the_correction() -> None:
    # The fold's residual is taken about the anchor through the linearisation at the estimate; the
    # anchor far from it (the zero prior against a 5 m correction) must move by the range's pull.
    items = offset_ranges(seed=4, noise_m=SIGMA_M)
    prior = np.eye(2) * PRIOR_SIGMA_M**2
    one = Horizon(1)
    one.reset(np.zeros(2), prior, 0.0, [])
    x = TRUE_C.copy()
    for s in items:
        x, _ = one.update(s, x, no_noise, no_gauge)
    # With a horizon of one every range but the last lives in the anchor: the estimate still finds the
    # correction, which the anchor alone (zero mean) could not.
    p_sigma = math.sqrt(float(np.max(np.linalg.eigvalsh(fit_window(x, items, prior)[1]))))
    assert float(np.linalg.norm(x - TRUE_C)) < 4.0 * p_sigma
    assert float(np.linalg.norm(x)) > 0.5 * float(np.linalg.norm(TRUE_C))


def test_the_horizon_is_honest_where_the_one_range_update_is_not() -> None:
    # test_ekf's xfail (issue 12): 5 cm ranges, biases 2-3 sigma out in the prior. The one-range
    # iterated update ends at NEES 21.5; refitting the newest 40 ranges at the newest estimate keeps
    # the range information pointing where the ranges are.
    sc = Scenario(lv_bias_deg=6.0, fv_bias_deg=-8.0, sigma_m=0.05)
    ekf, mission, err = run(sc, EkfConfig(prior=WIDE, horizon_ranges=40))
    est = ekf.estimate()
    assert ekf.accepted == 180
    assert ekf.rejected == 0
    assert nees(est, mission.true_c(est.t)) < CHI2_2_999, err

"""Tests for the EKF's gauge floor: no more known along the drift model's gauge than the prior says.

:func:`~coopnav.estimators.ekf.model.gauge_floored` on the drift model's matrices (a six-state
prior with the default sigmas: origins 100 m, compass 3 deg, scale 0.2 %, and ranges whose
Jacobians, taken at earlier states, are not orthogonal to the current gauge), and
:func:`~coopnav.estimators.ekf.model.gauge_information`, the prior's information along it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from tolerances import float_tolerance

from coopnav.estimators.ekf import EkfConfig
from coopnav.estimators.ekf.config import prior_covariance
from coopnav.estimators.ekf.model import gauge_floored, gauge_information, unit_gauge
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.protocol import Pair
from coopnav.frames import FloatArray
from coopnav.messages import NavSample
from coopnav.models.drift import DriftPrior, gauge_direction

RANGE_SIGMA_M = 0.5
RANGES = 40
GAUGE_PART = 0.1
#: The operations on the longest path: two 6x6 solves (n^3 / 3 each) and the rank-one sum.
N_OPS = 2 * 6**3
#: A state whose compass biases are 3 and 7 deg (b = -sin(beta)), its origin offset (-120, 80) m.
BIASED = np.array([-120.0, 80.0, -0.001, -math.sin(math.radians(3.0)), 0.002, -math.sin(math.radians(7.0))])
LV_START, FV_START = (300.0, 50.0), (0.0, 0.0)


def case(seed: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A prior, a posterior whose ranges saw a little along the gauge, and the gauge (unit)."""
    rng = np.random.default_rng(seed)
    p0 = prior_covariance(EkfConfig())
    x = np.array([120.0, -80.0, 0.002, 0.05, -0.001, -0.03])
    n = gauge_direction(x, np.array(LV_START), np.array(FV_START))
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


def inputs_from(lv: tuple[float, float], fv: tuple[float, float], until_s: float = 1.0) -> RelativeInputs:
    """Both vehicles at rest at their DR origins from t = 0 to ``until_s``."""
    out = RelativeInputs(Pair())
    for t in (0.0, until_s):
        out.add(NavSample(t, "lv", lv[0], lv[1], 10.0, 0.0, 0.0))
        out.add(NavSample(t, "fv", fv[0], fv[1], 20.0, 0.0, 0.0))
    return out


# --- gauge_floored -----------------------------------------------------------------------------


def test_the_information_along_the_gauge_becomes_the_priors() -> None:
    p0, p, n = case(0)
    q0 = information_along(p0, n)
    assert information_along(p, n) > 10.0 * q0  # the case does what it is for
    floored = gauge_floored(p, n, q0)
    tol = float_tolerance(q0, N_OPS, float(np.linalg.cond(floored)))
    assert abs(information_along(floored, n) - q0) <= tol


def test_only_the_gauge_grows_and_a_range_orthogonal_to_it_keeps_its_gain() -> None:
    p0, p, n = case(1)
    floored = gauge_floored(p, n, information_along(p0, n))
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


def test_a_covariance_within_the_priors_information_is_returned_as_it_is() -> None:
    p0, _, n = case(3)
    q0 = information_along(p0, n)
    assert gauge_floored(p0, n, q0) is p0
    wider = 4.0 * p0
    assert gauge_floored(wider, n, q0) is wider


@pytest.mark.parametrize("q0", [0.0, -1.0, math.nan, math.inf])
def test_no_usable_prior_information_changes_nothing(q0: float) -> None:
    _, p, n = case(4)
    assert gauge_floored(p, n, q0) is p


# --- gauge_information -------------------------------------------------------------------------


def test_with_no_bias_the_prior_along_the_gauge_is_the_states_linear_prior() -> None:
    # At zero biases a turn moves b alone, so the state's linear (a, b) prior and the drift's own agree.
    config = EkfConfig()
    inputs = inputs_from(LV_START, FV_START)
    x = np.array([-120.0, 80.0, 0.0, 0.0, 0.0, 0.0])
    n = unit_gauge(config, inputs, x)
    assert n is not None
    expected = information_along(prior_covariance(config), n)
    got = gauge_information(config, inputs, x, 0.0)
    assert abs(got - expected) <= float_tolerance(expected, N_OPS)


def test_a_turn_keeps_the_speed_scales_so_their_prior_knows_nothing_of_it() -> None:
    inputs = inputs_from(LV_START, FV_START)
    tight, loose = EkfConfig(), EkfConfig(prior=DriftPrior(scale_error_sigma=0.05))
    q_tight = gauge_information(tight, inputs, BIASED, 0.0)
    assert q_tight == gauge_information(loose, inputs, BIASED, 0.0)
    # The state's linear prior counts b^2 / sigma_a^2 of the 7 deg bias along the gauge: several times more.
    n = unit_gauge(tight, inputs, BIASED)
    assert n is not None
    assert information_along(prior_covariance(tight), n) > 3.0 * q_tight


def test_the_compass_walk_since_the_start_weakens_it() -> None:
    config = EkfConfig(drift_walk_per_sqrt_s=1e-3)
    inputs = inputs_from(LV_START, FV_START, until_s=3600.0)
    at_start = gauge_information(config, inputs, BIASED, 0.0)
    assert at_start == gauge_information(dataclasses.replace(config, drift_walk_per_sqrt_s=0.0), inputs, BIASED, 0.0)
    # An hour at 1e-3 / sqrt(s) is 3.6e-3 of variance on each bias, 1.3 times the 3 deg prior's 2.7e-3.
    assert gauge_information(config, inputs, BIASED, 3600.0) < 0.5 * at_start


def test_the_offset_model_has_no_gauge() -> None:
    assert gauge_information(EkfConfig(model="offset"), inputs_from(LV_START, FV_START), np.zeros(2), 0.0) == 0.0

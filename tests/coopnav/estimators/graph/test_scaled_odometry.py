"""Tests for coopnav.estimators.graph.scaled_odometry: the odometry scale error as an unknown."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest
from tolerances import EPS, LIBM_ULPS, forward_difference_tolerance

from coopnav.errors import ConfigError
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph.scaled_odometry import scaled_odometry_factor
from coopnav.estimators.graph.terms import OdometryTerm
from coopnav.estimators.parts import SolverConfig

KEYS = (int(gtsam.symbol("x", 0)), int(gtsam.symbol("x", 1)))
SCALE = int(gtsam.symbol("k", 0))
INCREMENT = (12.0, -3.0, 0.4)
NOISE = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.05, 0.02, 0.01]))
#: Central differences: a step near the cube root of eps balances truncation and rounding.
STEP = 1e-5


def _values(s: float) -> gtsam.Values:
    values = gtsam.Values()
    values.insert(KEYS[0], gtsam.Pose2(3.0, 4.0, 0.7))
    values.insert(KEYS[1], gtsam.Pose2(14.5, 10.0, 1.05))  # not the increment's end: a real residual
    values.insert(SCALE, s)
    return values


def _error(factor: gtsam.CustomFactor, values: gtsam.Values) -> np.ndarray:
    return np.asarray(factor.unwhitenedError(values))


def test_the_error_is_the_built_in_between_factor_of_the_scaled_increment() -> None:
    s = 0.03
    factor = scaled_odometry_factor(NOISE, KEYS, SCALE, INCREMENT)
    x, y, theta = INCREMENT
    want = gtsam.BetweenFactorPose2(*KEYS, gtsam.Pose2(x / (1 + s), y / (1 + s), theta), NOISE)
    values = _values(s)
    # Both run the same GTSAM arithmetic on the same numbers; only 1 / (1 + s) against x / (1 + s) rounds apart.
    tol = 8 * EPS * 20.0
    assert np.allclose(_error(factor, values), np.asarray(want.unwhitenedError(values)), rtol=0.0, atol=tol)


@pytest.mark.parametrize("heading", [0.4, 1e-3, 1e-7, 0.0])
def test_the_error_and_pose_jacobians_are_the_built_in_between_factors(heading: float) -> None:
    """Written out in floats (no factor made per call), the factor still answers as GTSAM's own.

    Headings from a turn to none at all reach each of GTSAM's ``Logmap`` branches (its cuts at
    1e-10 and, for the derivative, 1e-5 rad) through the residual heading.
    """
    s = 0.03
    increment = (INCREMENT[0], INCREMENT[1], heading)
    factor = scaled_odometry_factor(NOISE, KEYS, SCALE, increment)
    x, y, _ = increment
    want = gtsam.BetweenFactorPose2(*KEYS, gtsam.Pose2(x / (1 + s), y / (1 + s), heading), NOISE)
    values = _values(s)
    start = values.atPose2(KEYS[0])
    # The second node where the increment ends, off by centimetres and the heading residual itself.
    values.update(KEYS[1], start.compose(gtsam.Pose2(x / (1 + s) + 0.02, y / (1 + s) - 0.03, 2.0 * heading)))
    # The same formulas on the same numbers, in another order of rounding: some 20 operations on
    # values up to 20 m (the poses' size) each way, sines and cosines among them.
    tol = 2 * 20 * LIBM_ULPS * EPS * 20.0
    assert np.allclose(_error(factor, values), np.asarray(want.unwhitenedError(values)), rtol=0.0, atol=tol)
    ours, _ = factor.linearize(values).jacobian()
    theirs, _ = want.linearize(values).jacobian()
    sigmas = np.array([0.05, 0.02, 0.01])
    # LogmapDerivative's heading column is v / w - v cot(w / 2) / 2: two terms of |v| / w that
    # cancel, so the errors' rounding (tol) comes back divided by the residual heading w, which
    # here is the heading itself; at and below GTSAM's 1e-5 cut the form is linear in v.
    w = abs(heading)
    jacobian_tol = tol if w <= 1e-5 else tol * (1.0 + 1.0 / w)
    # Unwhitened, so the bound is in metres and radians; the scale's column is the other test's.
    assert np.allclose(ours[:, :6] * sigmas[:, None], theirs * sigmas[:, None], rtol=0.0, atol=jacobian_tol)


@pytest.mark.parametrize("s", [0.0, 0.05, -0.2])
def test_the_jacobians_are_the_errors_derivatives(s: float) -> None:
    factor = scaled_odometry_factor(NOISE, KEYS, SCALE, INCREMENT)
    values = _values(s)
    linear = factor.linearize(values)
    a, _ = linear.jacobian()
    sigmas = np.array([0.05, 0.02, 0.01])
    a = a * sigmas[:, None]  # unwhiten: the rows are divided by the sigmas
    # A central difference errs by |f'''| h^2 / 6 (below forward_difference_tolerance's curvature
    # term given |f'''| h) plus its two values' rounding over h. The poses are some 20 m from the
    # origin and the residual's third derivatives in a unit tangent step of that order; each
    # error takes some 20 operations, sines and cosines among them (LIBM_ULPS).
    tol = forward_difference_tolerance(STEP, 20.0 * LIBM_ULPS, 20.0 * STEP, n_ops=20)
    for col, (key, dim) in enumerate(((KEYS[0], 3), (KEYS[1], 3), (SCALE, 1))):
        for j in range(dim):
            delta = np.zeros(dim)
            delta[j] = STEP
            ends = []
            for sign in (1.0, -1.0):
                moved = gtsam.Values(values)
                if key == SCALE:
                    moved.update(SCALE, s + sign * STEP)
                else:
                    moved.update(key, values.atPose2(key).retract(sign * delta))
                ends.append(_error(factor, moved))
            numeric = (ends[0] - ends[1]) / (2.0 * STEP)
            assert a[:, 3 * col + j] == pytest.approx(numeric, abs=tol)


def test_only_the_incremental_modes_carry_the_scale_by_default() -> None:
    assert not GraphConfig().scale_in_state
    assert GraphConfig(solver=SolverConfig(mode="isam2")).scale_in_state
    assert GraphConfig(solver=SolverConfig(mode="fixed-lag")).scale_in_state
    assert not GraphConfig(solver=SolverConfig(mode="isam2"), scale_unknown="off").scale_in_state


def test_a_bad_scale_unknown_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"scale_unknown='on': choose one of 'auto', 'off'"):
        GraphConfig(scale_unknown="on")  # type: ignore[arg-type]


def test_the_term_noise_is_the_built_in_factors() -> None:
    term = OdometryTerm("lv", KEYS, INCREMENT, 12.4, 10.0, 0.0)
    cfg = GraphConfig()
    want = term.factor(cfg).noiseModel().sigmas()
    assert np.array_equal(term.noise(cfg).sigmas(), want)
    assert math.isfinite(float(want[0]))

"""Tests for coopnav.estimators.graph.profile: range unknowns solved folded, without iterating the CustomFactor.

The fleet of ``test_fleet_graph`` (three vehicles on circles, two beacons, exact
ranges) with a common range scale error and a bias on one vehicle-to-vehicle link:
every range's factor is custom, so the batch solver folds them all.
"""

from __future__ import annotations

import math
from typing import Any

import gtsam
import numpy as np
import pytest
from test_fleet_graph import Fleet, solve, stream, worst_error
from tolerances import float_tolerance, solver_tolerance

from coopnav.estimators.graph import FleetGraph
from coopnav.estimators.graph.factors import link_name
from coopnav.estimators.graph.keys import SCALE
from coopnav.estimators.graph.polish import polish, tight_lm
from coopnav.estimators.graph.profile import STEP_SIGMAS, kernel_weights
from coopnav.estimators.graph.solvers import BatchSolver
from coopnav.estimators.parts import KERNELS, RangeModel, RobustKernel, SolverConfig

SCALE_ERROR = 0.05
BIASES = {link_name("v2", "v3"): -0.8}
#: How far the unknowns are moved off the minimum before the step is compared (a scale, metres).
OFFSET = 0.01


@pytest.fixture(scope="module")
def scaled() -> tuple[FleetGraph, FleetGraph, dict[str, np.ndarray]]:
    msgs, truth = stream(Fleet(scale=SCALE_ERROR, bias_m=BIASES))
    ranges = RangeModel(scale=True, bias=True)
    batch = solve(msgs, SolverConfig(mode="batch"), ranges)
    isam2 = solve(msgs, SolverConfig(mode="isam2", update_every=10), ranges)
    return batch, isam2, truth


def test_every_custom_range_is_folded(scaled: tuple[FleetGraph, FleetGraph, dict[str, np.ndarray]]) -> None:
    batch, _, _ = scaled
    solver = batch.core.solver
    assert isinstance(solver, BatchSolver)
    assert len(solver.profile.ranges) == batch.ranges_used
    # Every link's bias and the scale: nine links (six to beacons, three between vehicles) and one.
    assert len(solver.profile.keys) == 9 + 1
    assert all(isinstance(solver.graph.at(u.index), gtsam.CustomFactor) for u in solver.profile.ranges)


def test_step_is_the_custom_graphs_gauss_newton_step(
    scaled: tuple[FleetGraph, FleetGraph, dict[str, np.ndarray]],
) -> None:
    batch, _, _ = scaled
    solver = batch.core.solver
    assert isinstance(solver, BatchSolver)
    profile, values = solver.profile, solver.solution()
    theta = {k: values.atDouble(k) + OFFSET for k in profile.keys}
    x = gtsam.Values(values)
    for k in theta:
        x.erase(k)
    folded, priors = profile.folded(solver.graph, theta)
    x = polish(folded, x)
    d_theta, d_x, _ = profile.step(folded, priors, x, theta)
    joint = gtsam.Values(x)
    for k, v in theta.items():
        joint.insert(k, v)
    reference = solver.graph.linearize(joint).optimize()  # the CustomFactor graph's own step
    want = np.array([reference.at(k)[0] for k in theta])
    # Two solves of one system, each rounding ~n ops on values of the step's size, amplified by
    # the system's condition (the pose chain with its loose heading priors: 1e6 at most here).
    n = solver.graph.size()
    tol = float_tolerance(float(np.abs(want).max()), n, condition=1e6)
    np.testing.assert_allclose(d_theta, want, rtol=0.0, atol=tol)
    for key in (batch.core.chains["v2"].keys[-1], batch.core.chains["v3"].keys[5]):
        np.testing.assert_allclose(d_x.at(key), reference.at(key), rtol=0.0, atol=tol)


def test_batch_matches_the_custom_factor_solve(scaled: tuple[FleetGraph, FleetGraph, dict[str, np.ndarray]]) -> None:
    batch, isam2, truth = scaled
    got, want = batch.result(), isam2.result()
    sigmas = batch.unknown_sigmas()  # the joint covariance, from one linearisation of the custom graph
    params = tight_lm()
    cost = float(isam2.core.factors().error(isam2.solution()))
    n = int(isam2.core.factors().size())

    # The batch stops once its step is STEP_SIGMAS of its standard errors (Gauss-Newton shrinks
    # the step at a rate below 1/2 here, so what is left is at most the last step); iSAM2's
    # answer is polished (the tight LM's rule).
    def tol(sigma: float) -> float:
        return STEP_SIGMAS * sigma + solver_tolerance(sigma, cost, params.getRelativeErrorTol(),
                                                      params.getAbsoluteErrorTol(), n_terms=n)  # fmt: skip

    assert got.range_scale is not None
    assert want.range_scale is not None
    assert got.range_scale == pytest.approx(want.range_scale, abs=tol(sigmas[SCALE]))
    for link, b in want.biases_m.items():
        assert got.biases_m[link] == pytest.approx(b, abs=tol(sigmas[link]))
    # And both found the truth (exact ranges: the priors' pull alone separates them).
    assert got.range_scale == pytest.approx(SCALE_ERROR, abs=5.0 * sigmas[SCALE])
    assert got.biases_m[link_name("v2", "v3")] == pytest.approx(-0.8, abs=5.0 * sigmas[link_name("v2", "v3")])
    assert worst_error(batch, truth) < 0.05


@pytest.mark.parametrize("kind", KERNELS)
def test_kernel_weights_are_gtsams(kind: str) -> None:
    robust = RobustKernel(kind)  # type: ignore[arg-type]
    u = np.array([0.0, 0.3, -1.2, 2.0, -3.5, 8.0])
    got = kernel_weights(robust, u)
    if kind == "none":
        np.testing.assert_array_equal(got, np.ones_like(u))
        return
    kernels: dict[str, Any] = {"huber": gtsam.noiseModel.mEstimator.Huber, "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
               "tukey": gtsam.noiseModel.mEstimator.Tukey}  # fmt: skip
    model = kernels[kind].Create(robust.k)
    want = np.array([model.weight(abs(v)) for v in u])
    np.testing.assert_allclose(got, want, rtol=float_tolerance(1.0, 8), atol=0.0)
    assert math.isfinite(float(got.sum()))

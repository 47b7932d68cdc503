"""The incremental graphs on a robustness case: their odometry scale unknowns find the DR's scale errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import estimators_bench, robustness_cases
from coopnav.estimators import registry
from coopnav.estimators.graph import GraphConfig, PairGraph

#: A turning case (the FV circling) at a known drift: its 0.3 % scale errors (1.5 times the prior's
#: sigma) bend 40 min of DR by some 12 m.
DRIFT = robustness_cases.Drift(scales=(0.003, -0.003), biases_deg=(-2.0, 2.0))
SPEC = robustness_cases.Spec("turning", "turning", 20.0, 0.0, seed=12_050, given_drift=DRIFT)
#: A 3-sigma check on a Gaussian marginal: fails by chance once in 370.
SIGMAS = 3.0


@pytest.fixture(scope="module")
def case() -> robustness_cases.RobustCase:
    return robustness_cases.build(SPEC)


@pytest.mark.parametrize("name", ["fg-isam2", "fg-fixed-lag"])
def test_the_scale_unknowns_find_the_true_scale_errors(case: robustness_cases.RobustCase, name: str) -> None:
    est = registry.make_estimator(name, estimators_bench.PAIR)
    assert isinstance(est, PairGraph)
    estimates = estimators_bench.run_estimator(est, case.case)
    core = est.core
    truth = dict(zip(("lv", "fv"), DRIFT.scales, strict=True))
    for vehicle, s in core.scales().items():
        sigma = math.sqrt(float(core.solver.joint_covariance([core.scale_keys[vehicle]])[0, 0]))
        # The ranges inform it beyond its prior (measured: 0.13 % and 0.10 % against 0.2 %).
        assert sigma < est.config.prior.scale_error_sigma
        assert abs(s - truth[vehicle]) <= SIGMAS * sigma
    final = np.asarray(estimates[-1].offset) - case.case.truth[-1]
    cov = np.asarray(estimates[-1].cov).reshape(2, 2)
    # Inside the 3-sigma-equivalent ellipse of its own covariance (chi-square 2 at 0.9973: 11.83).
    assert float(final @ np.linalg.solve(cov, final)) <= -2.0 * math.log(1.0 - math.erf(SIGMAS / math.sqrt(2.0)))


def test_without_the_unknowns_the_isam2_graph_ends_beyond_the_crlb_scale(case: robustness_cases.RobustCase) -> None:
    cfg = GraphConfig(scale_unknown="off")
    est = registry.make_estimator("fg-isam2", estimators_bench.PAIR, cfg)
    estimates = estimators_bench.run_estimator(est, case.case)
    error = float(np.linalg.norm(np.asarray(estimates[-1].offset) - case.case.truth[-1]))
    with_unknowns = registry.make_estimator("fg-isam2", estimators_bench.PAIR)
    better = estimators_bench.run_estimator(with_unknowns, case.case)
    error_with = float(np.linalg.norm(np.asarray(better[-1].offset) - case.case.truth[-1]))
    # Measured: 12.5 m without (the scale errors' bend), 0.36 m with, against a CRLB scale of 7.6 m.
    assert error > float(case.crlb_scale_m[-1]) > SIGMAS * error_with

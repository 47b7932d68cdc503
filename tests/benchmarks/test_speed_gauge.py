"""The speed logs' fg-batch accuracy: scored where the unknown-offset prior leaves the gauge free.

Since the LV's origin became an unknown offset (100 m), the pair's common rotation about
the FV's origin rests on the compass priors alone: on the 1 h log the raw correction is
7.6 m off (a 0.37 deg turn times the range), the aligned one 0.91 m, as the
known-origin model's 0.86 m raw / 0.91 m aligned. These tests pin that: the aligned
error is at the Cramer-Rao scale, the raw one inside the estimate's own covariance, and
the keyframe ratio is taken between graphs with the same origin priors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from benchmarks import speed_parts
from benchmarks.speed_logs import LogSpec, SyntheticLog, generate
from coopnav.consistency import nees
from coopnav.crlb import bound_from_tracks, crlb_rmse_m
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.models.drift import DriftPrior, theta_of

#: The issue's "within 3 sigma of the CRLB-scale error".
CRLB_SIGMAS = 3.0
#: A 2-D error inside its covariance's 3-sigma region (the probability of 3 sigma in 1-D).
INSIDE = chi2.ppf(math.erf(3.0 / math.sqrt(2.0)), 2)


@pytest.fixture(scope="module")
def hour() -> SyntheticLog:
    return generate(LogSpec(hours=1.0))


def crlb_rms(log: SyntheticLog) -> float:
    """The smoothing bound's RMS over the range times (the drift model with the log's true biases and scales)."""
    spec, i = log.spec, log.range_index
    theta = [*theta_of(math.radians(spec.lv_bias_deg), spec.lv_scale),
             *theta_of(math.radians(spec.fv_bias_deg), spec.fv_scale)]  # fmt: skip
    bound = bound_from_tracks(log.range_times, log.fv.dr_ne[i], log.lv.dr_ne[i], log.fv.dr_ne[0], log.lv.dr_ne[0],
                              spec.fv_depth_m - spec.lv_depth_m, spec.range_sigma_m, theta, DriftPrior())  # fmt: skip
    return float(np.sqrt(np.mean(crlb_rmse_m(bound.smoothing) ** 2)))


def test_batch_aligned_error_is_at_the_crlb_scale(hour: SyntheticLog) -> None:
    out = speed_parts.batch_run(hour)
    bound = CRLB_SIGMAS * crlb_rms(hour)
    assert out["aligned_rmse_m"] <= bound
    # Alignment removes only the pair's common rotation and translation: never more than the raw error.
    assert out["aligned_rmse_m"] <= out["rmse_m"]


def test_batch_raw_error_lies_inside_its_covariance(hour: SyntheticLog) -> None:
    est = PairGraph(GraphConfig(calibrate="off"))
    for msg in hour.stream(truth=False):
        est.add(msg)
    est.finalize()
    worst = max(nees(est.estimate(float(t)), c) for t, c in zip(hour.range_times, hour.true_correction, strict=True))
    assert worst <= INSIDE
    raw, aligned = speed_parts.pair_rmse(hour, est)
    assert aligned <= CRLB_SIGMAS * crlb_rms(hour)
    assert aligned <= raw


def test_full_rate_graph_takes_the_keyframed_origin_priors(hour: SyntheticLog) -> None:
    est = PairGraph(GraphConfig(calibrate="off"))
    for msg in hour.stream(truth=False):
        est.add(msg)
    est.finalize()
    prior = DriftPrior()
    np.testing.assert_array_equal(speed_parts.origin_prior_sigmas(est.core, "fv"), prior.origin_sigmas())
    np.testing.assert_array_equal(speed_parts.origin_prior_sigmas(est.core, "lv"), prior.offset_origin_sigmas())


def test_keyframes_cost_at_most_the_target_against_full_rate_nodes() -> None:
    out = speed_parts.keyframing(hours=0.5)
    assert out["met"]
    assert out["rmse_ratio"] <= speed_parts.TARGET_KEYFRAME_RMSE_RATIO
    assert out["keyframe_aligned_rmse_m"] <= CRLB_SIGMAS * crlb_rms(generate(LogSpec(hours=0.5)))

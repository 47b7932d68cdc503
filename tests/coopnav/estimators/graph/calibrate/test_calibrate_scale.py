"""Tests for coopnav.estimators.graph.calibrate.scale: the odometry scale step."""

from __future__ import annotations

from calibration_logs import PAIR, log, solved_core

from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph import calibrate as cal
from coopnav.estimators.graph.pair import calibrate_log


def test_an_lv_odometry_scale_error_is_found_within_four_standard_errors() -> None:
    got = calibrate_log(log(0.05, along=0.002, scale_lv=0.04), GraphConfig(pair=PAIR))
    est = got.estimates["odometry_scale.lv"]
    assert abs(est.value - 0.04) <= 4.0 * est.sigma
    assert got.config.scale_of("lv") == est.value
    fv = got.estimates["odometry_scale.fv"]
    assert abs(fv.value) <= 4.0 * fv.sigma


def test_one_step_from_no_scale_points_at_the_true_one() -> None:
    core = solved_core(log(0.05, along=0.002, scale_lv=0.04), GraphConfig(pair=PAIR))
    values = core.solution()
    steps = cal.scale_steps(core, values, cal.variance_components(core, values))
    dc, sigma_c, _ = steps["lv"]
    # c = 1 / (1 + s): the true multiplier is 1 / 1.04, 0.038 below 1.
    assert abs(dc - (1.0 / 1.04 - 1.0)) <= 4.0 * sigma_c + 0.5 * abs(1.0 / 1.04 - 1.0)
    assert dc < 0.0

"""Tests for benchmarks.calibration_bench: its logs carry the noise they claim, and its goals read right."""

from __future__ import annotations

import dataclasses

import numpy as np

from benchmarks import calibration_bench as cb
from coopnav.estimators.parts import OdometryNoise
from coopnav.messages import RangeMeasurement


def test_noiseless_held_dr_is_the_truth_times_one_plus_the_scale() -> None:
    cls = dataclasses.replace(cb.CLASSES["ground-robot"], odometry=OdometryNoise(1e-12, 1e-12, 0.0))
    t = np.arange(0.0, 61.0)
    truth = np.stack([10 * np.sin(t / 20), 8 * np.cos(t / 15)], -1)
    dr, heading = cb.held_dr(truth, np.arange(2, 60, 2, dtype=np.int64), cls, 0.05, 0.0, np.random.default_rng(0))
    np.testing.assert_allclose(dr - dr[0], 1.05 * (truth - truth[0]), atol=1e-9)
    step = np.diff(truth, axis=0)
    np.testing.assert_allclose(heading[:-1], np.arctan2(step[:, 1], step[:, 0]))


def test_every_class_states_half_a_metre_whatever_its_true_range_noise() -> None:
    c = cb.case("sloppy-modem")
    ranges = [m for m in c.stream if isinstance(m, RangeMeasurement)]
    assert {r.sigma_m for r in ranges} == {cb.STATED_SIGMA_M}
    assert cb.CLASSES["sloppy-modem"].range_sigma_m == 10 * cb.STATED_SIGMA_M
    assert len(ranges) == c.truth.shape[0]


def test_goals_miss_a_calibrated_value_30_percent_off_and_a_slow_rmse_only() -> None:
    row = {"values": {"a": {"rel_error": 0.31, "calibrated_group": True},
                      "b": {"rel_error": 0.9, "calibrated_group": False}},
           "smoothers": {"calibrated": {"rmse_m": 1.0}, "true-noise": {"rmse_m": 1.0}}}  # fmt: skip
    assert cb.goals(row) == ["a: 31% off"]
    row["smoothers"]["calibrated"]["rmse_m"] = 1.2
    assert len(cb.goals(row)) == 2

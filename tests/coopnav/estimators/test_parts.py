"""Tests for coopnav.estimators.parts: every shared config part names a bad value and the fix."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators.parts import Gate, OdometryNoise, RangeModel, RobustKernel, SolverConfig


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: OdometryNoise(along_sigma_frac=0.0), r"along_sigma_frac=0.0 must be > 0"),
        (lambda: OdometryNoise(cross_sigma_frac=math.nan), r"cross_sigma_frac=nan"),
        (lambda: OdometryNoise(heading_walk_deg_per_sqrt_h=-1.0), r"heading_walk_deg_per_sqrt_h=-1.0"),
        (lambda: OdometryNoise(report_sigma_m=-0.5), r"report_sigma_m=-0.5"),
        (lambda: RangeModel(sigma_m=0.0), r"sigma_m=0.0 m must be > 0"),
        (lambda: RangeModel(sigma_m=math.inf), r"sigma_m=inf"),
        (lambda: RangeModel(bias_sigma_m=-1.0), r"bias_sigma_m=-1.0"),
        (lambda: RangeModel(scale_sigma=0.9), r"scale_sigma=0.9"),
        (lambda: RobustKernel(kind="welsch"), r"kind='welsch': choose one of 'none', 'huber', 'cauchy', 'tukey'"),  # type: ignore[arg-type]
        (lambda: RobustKernel(k=0.0), r"k=0.0 must be > 0"),
        (lambda: Gate(probability=0.0), r"probability=0.0 must be > 0 \(1.0 disables the gate\)"),
        (lambda: Gate(probability=1.5), r"probability=1.5"),
        (lambda: Gate(ungated_ranges=-1), r"ungated_ranges=-1 must be an integer >= 0"),
        (lambda: Gate(lockout=0), r"lockout=0 must be an integer >= 1"),
        (lambda: SolverConfig(mode="smooth"), r"mode='smooth': choose one of 'batch', 'isam2', 'fixed-lag'"),  # type: ignore[arg-type]
        (lambda: SolverConfig(lag_s=0.0), r"lag_s=0.0"),
        (lambda: SolverConfig(factorization="LU"), r"factorization='LU'"),  # type: ignore[arg-type]
        (lambda: SolverConfig(start_ranges=-3), r"start_ranges=-3"),
        (lambda: SolverConfig(update_every=0), r"update_every=0"),
    ],
)
def test_each_part_names_the_bad_value(make: Callable[[], object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        make()


def test_range_model_sigma_prefers_the_config() -> None:
    assert RangeModel().sigma(0.7) == 0.7
    assert RangeModel(sigma_m=2.0).sigma(0.7) == 2.0


def test_zero_heading_walk_and_zero_report_sigma_are_allowed() -> None:
    assert OdometryNoise(heading_walk_deg_per_sqrt_h=0.0, report_sigma_m=0.0).heading_walk_deg_per_sqrt_h == 0.0

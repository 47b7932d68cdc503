"""StudyConfig validation and derived values."""

from __future__ import annotations

import numpy as np
import pytest

from coopnav.correction import TestPointLayout
from coopnav.errors import ConfigError
from sim.study.config import StudyConfig


def test_thesis_defaults_and_the_49_bias_pairs() -> None:
    cfg = StudyConfig()
    lv, fv = cfg.bias_grid_deg()
    assert len(lv) == 49
    assert sorted(set(lv.tolist())) == [-3.0, -2.5, -2.0, -1.5, -1.0, -0.5, 0.0]
    assert sorted(set(fv.tolist())) == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    # L1 distance 200 m at 1.5 m/s plus the 5 % turn margin.
    np.testing.assert_allclose(cfg.transit_times_s(), [140.0])


def test_one_fixed_bias_sweeps_the_other_only() -> None:
    lv, fv = StudyConfig(lv_bias_deg=-1.0).bias_grid_deg()
    assert lv.tolist() == [-1.0] * 7
    assert fv.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]


def test_auto_transit_times_apply_to_every_leg() -> None:
    cfg = StudyConfig(test_points=TestPointLayout.from_pairs([(-200, 100), (-200, -100), (-100, 0)]))
    np.testing.assert_allclose(cfg.transit_times_s(), [140.0, 140.0])


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("speed_mps", -1.0, r"speed_mps=-1.0 m/s must be > 0"),
        ("speed_mps", 0.0, r"speed_mps=0.0 m/s must be > 0"),
        ("heading_deg", 400.0, r"heading_deg=400.0 deg is outside \[-360, 360\]"),
        ("lv_bias_deg", 181.0, r"lv_bias_deg=181.0 deg is outside \[-180, 180\]"),
        ("fv_bias_deg", float("nan"), r"fv_bias_deg=nan deg is not a finite number"),
        ("dr_time_s", -1.0, r"dr_time_s=-1.0 s must be >= 0"),
        ("transit_time_s", -1.0, r"transit_time_s=-1.0 s must be >= 0"),
        ("delay_s", float("inf"), r"delay_s=inf s is not a finite number"),
        ("p_spurious", 1.5, r"p_spurious=1.5 is outside \[0, 1\]"),
        ("max_spurious_m", -2.0, r"max_spurious_m=-2.0 m must be >= 0"),
        ("iterations", 0, r"iterations=0 must be an integer >= 1"),
        ("corrections", 1.5, r"corrections=1.5 must be an integer >= 1"),
        ("seed", -1, r"seed=-1 must be an integer >= 0"),
        ("forced_error_m", (1.0,), r"forced_error_m=\(1.0,\) must be \(north, east\)"),
        ("repeat_model", "sometimes", r"repeat_model='sometimes': use 'matlab' or 'continuous'"),
    ],
)
def test_bad_values_name_the_field(field: str, value: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        StudyConfig(**{field: value})  # type: ignore[arg-type]

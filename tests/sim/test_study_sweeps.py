"""The thesis's trends (Ch. V.E) and the sweep mechanics."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from coopnav.errors import ConfigError
from sim.study.config import StudyConfig
from sim.study.sweeps import SWEEPS, run_sweep, with_baseline_distance, with_baseline_length


def _residuals(name: str, values: list[float], **overrides: float) -> list[float]:
    cfg = dataclasses.replace(StudyConfig(), **(dict(SWEEPS[name].defaults) | overrides))
    return [p["residual_mean_m"] for p in run_sweep(SWEEPS[name], cfg, values)]


def test_residual_grows_with_time_between_tps() -> None:
    res = _residuals("transit-time", [0, 200, 400, 600, 800, 1000])
    assert all(b > a for a, b in itertools.pairwise(res))
    assert res[-1] > 10 * res[0]


def test_residual_grows_with_baseline_length() -> None:
    res = _residuals("baseline-length", [50, 200, 400, 800])
    assert all(b > a for a, b in itertools.pairwise(res))


def test_residual_degrades_near_the_baseline_and_beyond_four_baseline_lengths() -> None:
    xs = [0.0, 50.0, 200.0, 400.0, 600.0, 800.0, 1200.0, 2000.0]
    res = dict(zip(xs, _residuals("baseline-distance", xs), strict=True))
    best = min(res, key=res.__getitem__)
    assert 200.0 <= best <= 800.0  # between 1 and 4 baseline lengths
    assert res[0.0] > 3 * res[best]
    assert res[2000.0] > res[1200.0] > res[800.0] > res[best]
    assert res[2000.0] > 3 * res[best]


def test_spurious_ranges_degrade_the_correction_with_their_size() -> None:
    res = _residuals("range-errors", [0, 10, 20], iterations=50)
    assert res[0] < res[1] < res[2]


def test_baseline_geometry_helpers() -> None:
    cfg = StudyConfig()
    stretched = with_baseline_length(cfg, 600.0).test_points.horizontal
    np.testing.assert_allclose(stretched, [[-200.0, 300.0], [-200.0, -300.0]])
    moved = with_baseline_distance(cfg, 50.0).test_points.horizontal
    np.testing.assert_allclose(moved, [[-50.0, 100.0], [-50.0, -100.0]])
    assert with_baseline_distance(cfg, 200.0).test_points.horizontal.tolist() == cfg.test_points.horizontal.tolist()


def test_sweeps_reject_bad_values() -> None:
    with pytest.raises(ConfigError, match=r"baseline length=0\.0 m must be > 0"):
        run_sweep(SWEEPS["baseline-length"], StudyConfig(), [0.0])
    with pytest.raises(ConfigError, match=r"transit time=-1\.0 s must be >= 0"):
        run_sweep(SWEEPS["transit-time"], StudyConfig(), [-1.0])
    with pytest.raises(ConfigError, match="got no values"):
        run_sweep(SWEEPS["transit-time"], StudyConfig(), [])


def test_each_swept_value_has_its_own_stream() -> None:
    cfg = StudyConfig(p_spurious=0.4, max_spurious_m=10.0, iterations=2)
    alone = run_sweep(SWEEPS["range-errors"], cfg, [10.0])
    both = run_sweep(SWEEPS["range-errors"], cfg, [10.0, 20.0])
    assert both[0] == alone[0]

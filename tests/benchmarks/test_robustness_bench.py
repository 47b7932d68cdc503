"""Tests for benchmarks.robustness_bench and its cases: what each case is, the bound, the goals, a tiny run."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks import cli, estimators_bench, robustness_bench, robustness_cases
from benchmarks.foreign_bench import WALK_DEG_PER_SQRT_S
from benchmarks.options import BenchOptions
from coopnav.crlb import crlb_rmse_m
from coopnav.estimators import registry
from coopnav.estimators.graph import PairGraph
from coopnav.messages import RangeMeasurement
from coopnav.models.drift import DriftPrior
from coopnav.parallel import ParallelConfig


def test_the_sweep_has_every_offset_at_8_bearings_on_3_paths_plus_the_spurious_groups() -> None:
    specs = robustness_cases.specs()
    per_path = 1 + 5 * 8  # a zero offset has no bearing
    counts = {g: sum(s.group == g for s in specs) for g in robustness_cases.GROUPS}
    assert counts == {"straight": per_path, "turning": per_path, "raster": per_path,
                      "spurious-first": 2 * (1 + 4), "spurious-20pct": 2 * (1 + 4)}  # fmt: skip
    assert len({s.seed for s in specs}) == len(specs)
    far = next(s for s in specs if s.offset_m == 200.0 and s.bearing_deg == 135.0)
    np.testing.assert_allclose(far.offset, 200.0 * np.array([-math.sqrt(0.5), math.sqrt(0.5)]), atol=1e-12)


def test_a_case_starts_at_minus_the_offset_and_the_spurious_first_range_is_15_km() -> None:
    spec = robustness_cases.Spec("spurious-first", "turning", 50.0, 90.0, seed=1, duration_s=300.0)
    built = robustness_cases.build(spec)
    drift = spec.drift
    # The correction is truth minus DR: at the first range (20 s) the origin offset plus 20 s of drift,
    # at most (1.5 + 2.6 m/s FV top speed on its circle) x 20 s x (sin |bias| + |scale|) of each vehicle.
    turn = sum(math.sin(math.radians(abs(b))) + abs(s) for b, s in zip(drift.biases_deg, drift.scales, strict=True))
    drift_bound = (1.5 + 2.6) * 20.0 * turn
    assert np.linalg.norm(built.case.truth[0] - np.array([0.0, -50.0])) < drift_bound
    ranges = [m for m in built.case.stream if isinstance(m, RangeMeasurement)]
    assert len(ranges) == 300 // robustness_cases.RANGE_EVERY_S
    assert ranges[0].range_m == robustness_cases.SPURIOUS_FIRST_M
    assert ranges[1].range_m < 500.0


def test_each_case_draws_its_drift_from_the_estimators_prior() -> None:
    specs = robustness_cases.specs()
    drifts = np.array([[*s.drift.scales, *s.drift.biases_deg] for s in specs])  # (n, 4): LV, FV scale; bias
    prior = robustness_cases.PRIOR
    sigmas = np.array([prior.scale_error_sigma] * 2 + [prior.compass_bias_sigma_deg] * 2)
    z = drifts / sigmas
    # 143 cases x 4 standard normals: each column's mean is within 4 standard errors of 0 and its
    # variance within 4 of 1 (a chi-square's variance is 2 / n), and no two cases share a drift.
    n = len(specs)
    assert np.all(np.abs(z.mean(axis=0)) < 4.0 / math.sqrt(n))
    assert np.all(np.abs(z.var(axis=0) - 1.0) < 4.0 * math.sqrt(2.0 / n))
    assert len({tuple(d) for d in drifts}) == n
    # Reproducible from the seed alone, and a given drift is flown as given.
    again = robustness_cases.Spec(specs[5].group, specs[5].path, specs[5].offset_m, specs[5].bearing_deg, specs[5].seed)
    assert again.drift == specs[5].drift
    given = robustness_cases.Drift((0.01, 0.0), (0.0, 0.0))
    fixed = robustness_cases.Spec("turning", "turning", 0.0, 0.0, seed=4, duration_s=300.0, given_drift=given)
    assert fixed.drift == given
    assert robustness_cases.describe(fixed)["scales"] == (0.01, 0.0)


def test_the_straight_run_is_far_less_determined_than_the_turning_one() -> None:
    def final_bound(path: str) -> float:
        return float(robustness_cases.build(robustness_cases.Spec(path, path, 0.0, 0.0, seed=2)).crlb_scale_m[-1])

    # Parallel lines leave the mirror and the common rotation; circling fixes both (measured: 143 m vs 7.6 m).
    assert final_bound("straight") > 10.0 * final_bound("turning")


def test_the_offset_bound_of_ranges_from_two_orthogonal_directions_is_sigma_squared_over_half_of_them() -> None:
    n, sigma = 40, 0.5
    # The relative position d - c points north for half the ranges, east for the others; no drift (M = 0),
    # so only c_0 is informed: n/2 ranges of information 1/sigma^2 along each axis.
    d = np.array([[100.0, 0.0] if k % 2 else [0.0, 100.0] for k in range(n)])
    bound = robustness_cases.offset_bound(d, np.zeros((n, 2)), np.zeros((n, 2, 4)), sigma, DriftPrior())
    np.testing.assert_allclose(bound[-1], np.eye(2) * sigma**2 / (n / 2), rtol=1e-9)
    assert float(crlb_rmse_m(bound[-1])) == pytest.approx(math.sqrt(2.0 * sigma**2 / 20), rel=1e-9)


def test_the_walk_variance_of_a_straight_line_is_q_v2_times_the_sum_of_squares() -> None:
    v, k = 1.5, 100
    track = np.stack([v * np.arange(0.0, 201.0), np.zeros(201)], -1)
    q = math.radians(WALK_DEG_PER_SQRT_S) ** 2
    # sum_{i=1..k} (v i)^2 = v^2 k (k + 1) (2k + 1) / 6
    expected = q * v**2 * k * (k + 1) * (2 * k + 1) / 6
    got = robustness_cases.walk_variance(track, np.array([k]))
    assert got[0] == pytest.approx(expected, rel=1e-12)


def _case(final: float, rmse: float, nees: float, status: str = "ok") -> dict[str, Any]:
    est = {"final_m": final, "rmse_m": rmse, "nees_final": nees, "status_final": status}
    return {"crlb_final_m": 10.0, "dr_final_m": 100.0, "dr_rmse_m": 50.0, "estimators": {"x": est}}


def test_the_goals_of_one_case() -> None:
    passes = robustness_bench._passes
    assert passes("turning", _case(29.0, 20.0, 1.0), "x") == {"crlb": True, "dr": True}
    # 31 m is beyond 3 x 10 m; an RMSE above DR's misses the dr goal even when the end is fine.
    assert passes("turning", _case(31.0, 60.0, 1.0), "x") == {"crlb": False, "dr": False}
    # On the straight run the mirror branch flagged ambiguous is honest; wrong with a small covariance is not.
    assert passes("straight", _case(90.0, 40.0, 500.0, "ambiguous"), "x") == {"crlb": True, "dr": True,
                                                                                "honest": True}  # fmt: skip
    assert passes("straight", _case(90.0, 40.0, 11.9), "x")["honest"] is False
    assert passes("straight", _case(90.0, 40.0, 11.7), "x")["honest"] is True  # inside -2 ln(0.0027) = 11.83


def test_a_tiny_run_writes_both_files_with_every_group_estimator_and_goal(tmp_path: Path) -> None:
    specs = [robustness_cases.Spec(g, p, 20.0, 45.0, seed=3 + i, duration_s=240.0)
             for i, (g, p) in enumerate([("straight", "straight"), ("raster", "raster"),
                                         ("spurious-20pct", "turning")])]  # fmt: skip
    measured = robustness_bench.measure(specs, BenchOptions(ParallelConfig(executor="serial")))
    robustness_bench.write(measured, tmp_path)
    saved = json.loads((tmp_path / robustness_bench.RESULT_JSON).read_text())
    assert list(saved["groups"]) == ["straight", "raster", "spurious-20pct"]
    for group, per in saved["groups"].items():
        assert list(per) == list(registry.names())
        expected = {"crlb", "dr", "consistent"} | ({"honest"} if group == "straight" else set())
        assert set(per["ekf"]["goals"]) == expected
        assert 0.0 <= per["ekf"]["coverage_95"] <= 1.0
    case = saved["cases"][1]
    assert (case["ranges"], case["offset_m"]) == (240 // 20, 20.0)
    # DR's error ends the offset (20 m) away but for 4 min of the case's drift: at most (1.5 + 2.6 m/s,
    # either vehicle's top speed, as above) x 240 s x (sin |bias| + |scale|) of each vehicle.
    drift = zip(case["biases_deg"], case["scales"], strict=True)
    turn = sum(math.sin(math.radians(abs(b))) + abs(sc) for b, sc in drift)
    assert abs(case["dr_final_m"] - 20.0) < (1.5 + 2.6) * 240.0 * turn
    md = (tmp_path / robustness_bench.RESULT_MD).read_text()
    assert "spurious-20pct" in md
    assert "Median final error" in md
    (tmp_path / robustness_bench.RESULT_MD).unlink()
    robustness_bench.rewrite(tmp_path)
    assert (tmp_path / robustness_bench.RESULT_MD).read_text() == md
    assert cli.BENCHMARKS["robustness"] == "benchmarks.robustness_bench"


def test_isam2_compares_branches_only_at_its_minimum_on_a_straight_run() -> None:
    """The straight run at a 50 m offset due east: iSAM2 lagging its ranges once moved to another branch.

    Against its lagging values (every window check found them unfit) a placement won, and it
    ended 228 m off where DR is 174 m off. Restarted at its minimum before each comparison, its
    solution fits every window and no placement beats it.
    """
    spec = next(s for s in robustness_cases.specs() if s.group == "straight" and s.offset_m == 50.0
                and s.bearing_deg == 90.0)  # fmt: skip
    est = registry.make_estimator("fg-isam2", estimators_bench.PAIR)
    estimators_bench.run_estimator(est, robustness_cases.build(spec).case)
    assert isinstance(est, PairGraph)
    assert est.branches.switched == 0
    assert est.branches.fits

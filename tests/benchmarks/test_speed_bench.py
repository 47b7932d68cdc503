"""Tests for benchmarks.speed_bench, speed_parts and speed_logs: structure on tiny logs, no timing assertions."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks import speed_bench, speed_parts
from benchmarks.options import BenchOptions
from benchmarks.speed_logs import LogSpec, generate, iter_chunks, stream_messages
from benchmarks.speed_plain import same_job_s
from coopnav.errors import ConfigError, EstimatorError
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.parts import SolverConfig
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement

#: Six minutes: 24 ranges at one every 15 s.
TINY_H = 0.1
TINY_RANGES = 24


def test_the_log_has_its_rates_and_sign_convention() -> None:
    spec = LogSpec(hours=TINY_H, range_sigma_m=1e-6)
    log = generate(spec)
    assert log.t.size == 361
    assert log.range_index.tolist() == list(range(15, 361, 15))
    assert log.true_correction.shape == (TINY_RANGES, 2)
    msgs = list(log.stream())
    assert sum(isinstance(m, NavSample) for m in msgs) == sum(isinstance(m, GroundTruth) for m in msgs) == 2 * 361
    ranges = [m for m in msgs if isinstance(m, RangeMeasurement)]
    assert len(ranges) == TINY_RANGES
    # Each range follows both DR samples of its time (an estimator can use it at once).
    first = msgs.index(ranges[0])
    assert [(type(m).__name__, getattr(m, "t", None)) for m in msgs[first - 4 : first]] == [
        ("NavSample", 15.0), ("NavSample", 15.0), ("GroundTruth", 15.0), ("GroundTruth", 15.0),
    ]  # fmt: skip
    # c = e_LV - e_FV, so the true LV-minus-FV position is (LV DR - FV DR) + c.
    i = log.range_index
    truth = (log.lv.dr_ne[i] - log.fv.dr_ne[i]) + log.true_correction
    slant = np.hypot(np.hypot(truth[:, 0], truth[:, 1]), spec.fv_depth_m - spec.lv_depth_m)
    np.testing.assert_allclose(log.range_m, slant, atol=1e-4)
    # The DR drifts from the truth (bias and scale): a correction to find.
    assert float(np.linalg.norm(log.true_correction[-1])) > 1.0


def test_the_lazy_stream_is_the_whole_log_across_chunks() -> None:
    spec = LogSpec(hours=1.5, seed=3)  # two chunks: DR integrates across the boundary
    assert len(list(iter_chunks(spec))) == 2
    whole = list(generate(spec).stream(truth=False))
    assert list(stream_messages(spec, truth=False)) == whole
    dr = generate(spec).lv.dr_ne
    steps = np.hypot(*np.diff(dr, axis=0).T)
    assert steps.max() < 2.0 * spec.speed_mps  # no jump at the chunk boundary


def test_growth_exponent_fits_the_log_log_slope() -> None:
    poses = np.array([500, 3000, 12000, 36000])
    assert speed_parts.growth_exponent(poses, 1e-4 * poses**1.5) == pytest.approx(1.5)
    assert speed_parts.growth_exponent([100, 200], [1.0, 2.0]) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="two or more positive"):
        speed_parts.growth_exponent([100], [1.0])
    with pytest.raises(ValueError, match="two or more positive"):
        speed_parts.growth_exponent([100, 200], [0.0, 1.0])


def test_percentiles_are_in_milliseconds() -> None:
    out = speed_parts.percentiles_ms([0.001] * 99 + [0.010])
    assert out["p50_ms"] == pytest.approx(1.0)
    assert out["max_ms"] == pytest.approx(10.0)
    assert 1.0 <= out["p99_ms"] <= 10.0


def test_batch_run_reports_its_parts() -> None:
    out = speed_parts.batch_run(generate(LogSpec(hours=TINY_H)))
    assert out["poses"] == 2 * (TINY_RANGES + 1)
    assert out["wall_s"] == pytest.approx(out["build_s"] + out["solve_s"] + out["covariance_s"], rel=1e-6)
    assert out["wall_s"] == pytest.approx(out["gtsam_s"] + out["python_s"])
    assert 0.0 < out["gtsam_s"] < out["wall_s"]
    # 24 ranges: a checkpoint solve after each of the first 10, then at 20 (isam2.EARLY, growth 2).
    assert 0.0 < out["checkpoint_s"] < out["gtsam_s"] - out["solve_s"]
    assert out["python_share"] == pytest.approx(out["python_s"] / (out["wall_s"] - out["checkpoint_s"]))
    assert 0.0 < out["rmse_m"] < 10.0


def test_python_share_is_not_lowered_by_extra_solves() -> None:
    # The same Python time beside 2 s more of checkpoint solving: the share of the job is unchanged,
    # where the share of the wall (python_s / wall_s) would have fallen from 0.5 to 0.4.
    lean = {"wall_s": 8.0, "python_s": 4.0, "checkpoint_s": 0.0}
    extra = {"wall_s": 10.0, "python_s": 4.0, "checkpoint_s": 2.0}
    assert speed_parts.python_share(lean) == speed_parts.python_share(extra) == 0.5


def test_keyframing_compares_against_a_node_at_every_sample() -> None:
    out = speed_parts.keyframing(hours=TINY_H)
    assert out["keyframe_poses"] == 2 * (TINY_RANGES + 1)
    assert out["full_rate_poses"] == 2 * 361
    assert out["rmse_ratio"] == pytest.approx(out["keyframe_aligned_rmse_m"] / out["full_rate_aligned_rmse_m"])
    assert math.isfinite(out["rmse_ratio"])
    assert out["met"] == (out["rmse_ratio"] <= speed_parts.TARGET_KEYFRAME_RMSE_RATIO)


@pytest.fixture(scope="module")
def tiny_results() -> dict[str, Any]:
    return speed_bench.measure(batch_hours=(0.05, TINY_H), latency_hours=TINY_H, memory_hours=(0.05, TINY_H),
                               keyframe_hours=0.05, compare_hours=(TINY_H, 0.05),
                               outputs_spec=LogSpec(hours=0.02, dr_rate_hz=10.0))  # fmt: skip


def test_speed_json_has_the_issue_format(tiny_results: dict[str, Any]) -> None:
    r = tiny_results
    assert [set(speed_bench.BATCH_KEYS) <= set(b) for b in r["batch"]] == [True, True]
    assert {"hours", "poses", "wall_s", "peak_mb", "rmse_m"} <= set(r["batch"][0])
    assert {"p50_ms", "p99_ms", "max_ms"} <= set(r["isam2"])
    assert {"p50_ms", "p99_ms", "max_ms", "peak_mb_6h", "peak_mb_24h"} <= set(r["fixed_lag"])
    assert "p50_ms" in r["ekf"]
    assert "p50_ms" in r["closed_form"]
    assert 0.0 < r["python_overhead_fraction"] < 1.0
    assert r["python_overhead_fraction"] == speed_parts.python_share(r["batch"][-1])
    assert r["python_share_with_checkpoints"] <= r["python_overhead_fraction"]
    assert math.isfinite(r["batch_growth_exponent"])
    assert len(r["loadavg_start"]) == len(r["loadavg_end"]) == 3
    assert set(r["targets"]) == {
        "batch_24h_s",
        "fixed_lag_p99_ms",
        "python_share",
        "keyframe_rmse_ratio",
        "ratio_pair",
        "ratio_fleet",
        "read_msg_s",
        "inspect_msg_s",
        "write_outputs_s",
    }
    side = r["side_by_side"]
    for name, vehicles in (("pair", 2), ("fleet", 5)):
        s = side[name]
        assert s["vehicles"] == vehicles
        # The same job on both sides: the fleet's scoring against the truth is out, and in the other ratio.
        assert s["ratio"] == pytest.approx(same_job_s(s["coopnav"]) / s["plain"]["wall_s"])
        assert s["ratio_with_scoring"] == pytest.approx(s["coopnav"]["wall_s"] / s["plain"]["wall_s"])
        assert (s["coopnav"].get("score_s", 0.0) > 0.0) == (name == "fleet")
        assert s["read_msg_s"] == pytest.approx(s["messages"] / s["coopnav"]["read_s"])
        assert s["screen_msg_s"] == pytest.approx(s["messages"] / s["screen_s"])
        # The plain script reads the DR and ranges, not the truth: every message but the truth's (half the rest).
        assert s["plain"]["messages"] < s["messages"]
    # 6 minutes: 361 samples of DR and truth of 2 vehicles, and 24 ranges.
    assert side["pair"]["messages"] == 4 * 361 + TINY_RANGES
    out = side["outputs"]
    assert set(out["per_output"]) == {"corrections.csv", "trajectories.csv", "smoothed.bag (compact)",
                                      "smoothed.bag (full)", "smooth.json", "smooth.png"}  # fmt: skip
    assert set(out["write_outputs"]) == set(out["cpu_s"]) == {"none", "compact", "full"}
    assert out["samples"] == round(0.02 * 3600 * 10) + 1
    json.dumps(r)  # all plain JSON


def test_run_writes_json_and_markdown(
    tiny_results: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    asked: list[dict[str, Any]] = []

    def measure(**kw: Any) -> dict[str, Any]:
        asked.append(kw)
        return tiny_results

    monkeypatch.setattr(speed_bench, "measure", measure)
    assert speed_bench.run(tmp_path) == 0
    assert asked == [speed_bench.scaled(1.0)]
    assert json.loads((tmp_path / "speed.json").read_text()) == tiny_results
    md = (tmp_path / "speed.md").read_text()
    assert md.startswith("# Speed and memory on long missions")
    assert "Keyframing" in md
    assert "load average" in md
    assert "## Side by side with plain GTSAM" in md
    assert "## Writing the outputs" in md


def test_hours_scales_every_mission() -> None:
    quick = speed_bench.scaled(0.5 / speed_bench.REFERENCE_HOURS)
    assert quick["compare_hours"] == (0.5, 0.125)
    assert quick["batch_hours"] == tuple(h / 48.0 for h in speed_bench.BATCH_HOURS)
    assert quick["latency_hours"] == speed_bench.LATENCY_HOURS / 48.0
    with pytest.raises(ConfigError, match="hours"):
        BenchOptions(hours=0.0)


# --- the estimator's bounded history (what the fixed-lag memory measurement relies on) -------------


def _fixed_lag(keep_history: bool, hours: float) -> PairGraph:
    est = PairGraph(GraphConfig(solver=SolverConfig(mode="fixed-lag", lag_s=300.0, keep_history=keep_history)))
    for msg in stream_messages(LogSpec(hours=hours), truth=False):
        est.add(msg)
    return est


def test_bounded_history_changes_no_estimate_and_keeps_only_the_window() -> None:
    kept, bounded = _fixed_lag(True, 0.5), _fixed_lag(False, 0.5)
    assert bounded.ranges_used == kept.ranges_used == 120
    # The same factors, values and order reach the solver either way: the same arithmetic, so equal
    # on any CPU (no tolerance to derive; dropping history that a factor still needed would not be).
    for t in (None, 1790.0):
        a, b = kept.estimate(t), bounded.estimate(t)
        np.testing.assert_array_equal(a.offset, b.offset)
        assert a.covariance == b.covariance
    # 300 s at 1 Hz per vehicle, plus the sample before the window.
    assert bounded.dr_samples <= 2 * 302 < kept.dr_samples
    # Both chains: the origin and the nodes of two windows (a range every 15 s).
    assert bounded.keyframes <= 2 * (1 + 2 * 300 // 15 + 1) < kept.keyframes
    with pytest.raises(EstimatorError, match="older than the fixed-lag window"):
        bounded.estimate(600.0)
    with pytest.raises(EstimatorError, match="keep_history=False"):
        bounded.factors()


def test_bounded_batch_keeps_only_the_dr_since_the_newest_node() -> None:
    cfg = GraphConfig(solver=SolverConfig(keep_history=False))
    bounded, kept = PairGraph(cfg), PairGraph()
    for msg in stream_messages(LogSpec(hours=0.25), truth=False):
        bounded.add(msg)
        kept.add(msg)
    a, b = kept.estimate(), bounded.estimate()
    np.testing.assert_array_equal(a.offset, b.offset)  # the same factors either way: the same arithmetic
    # A range every 15 s at 1 Hz DR: each track keeps at most the samples since its newest node.
    assert bounded.dr_samples <= 2 * 16 < kept.dr_samples

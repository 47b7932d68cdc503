"""benchmarks.ftl_bench: the runs, one short flight's statistics and the written results."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from benchmarks import ftl_bench, ftl_montecarlo
from benchmarks.ftl_flight import Flight, fly, statistics
from coopnav.estimators import registry
from coopnav.estimators.closed_form import ClosedFormConfig

STAT_KEYS = {"mean_m", "sd_m", "min_m", "max_m", "collisions", "messages_per_hour", "bytes_per_hour"}


def test_cases_names_and_shortened_drift_runs() -> None:
    runs = ftl_bench.cases(duration_s=300.0, seeds=(1, 2))
    drift = [f"drift-{est}/{seed}" for est in ftl_bench.ESTIMATORS for seed in (1, 2)]
    framed = [f"drift-fg-isam2-{frame}/{seed}" for frame in ("mini96", "micromodem32") for seed in (1, 2)]
    largest = [f"drift-fg-isam2-largest/{seed}" for seed in (1, 2)]
    assert list(runs) == ["perfect-comms", "dead-zone-60s", "dead-zone-60s-loiter", *drift, *framed, *largest]
    assert {runs[n].modem.frame for n in drift} == {"float64"}
    assert [runs[f"drift-fg-isam2-{f}/1"].modem.frame for f in ("mini96", "micromodem32")] == ["mini96", "micromodem32"]
    # Only the frame differs from the float64 run; only the offset rule in the "along" run.
    assert runs["drift-fg-isam2-micromodem32/2"].vehicle == runs["drift-fg-isam2/2"].vehicle
    assert {runs[n].simulation.duration_s for n in drift} == {300.0}
    assert runs["perfect-comms"].simulation.duration_s == 1800.0  # the thesis runs are not shortened
    assert [runs[f"drift-ekf/{s}"].simulation.seed for s in (1, 2)] == [1, 2]
    ftl = {n: next(v.ftl for v in runs[n].vehicle if v.ftl is not None) for n in runs}
    assert [ftl[f"drift-{est}/1"].estimator for est in ftl_bench.ESTIMATORS] == list(ftl_bench.ESTIMATORS)
    assert ftl["drift-fg-isam2/1"].follower.ftl.offset_rule == "along"  # the scenario's
    old_rule = ftl["drift-fg-isam2-largest/1"].follower.ftl
    assert (old_rule.offset_rule, old_rule.offset_sigmas) == ("largest", 3.0)
    assert dataclasses.replace(old_rule, offset_rule="along", offset_sigmas=0.0) == ftl["drift-fg-isam2/1"].follower.ftl
    assert ftl["drift-closed-form/1"].follower.test_points == ((-40.0, 30.0), (-40.0, -30.0))
    assert ftl["drift-ekf/1"].follower.test_points == ()
    # Registry names (and "none"); the closed form's onboard baseline is its own config, not a special case.
    assert ftl_bench.ESTIMATORS == ("none", "closed-form", "ekf", "fg-isam2")
    assert set(ftl_bench.ESTIMATORS) - {"none"} <= set(registry.names())
    assert ftl["drift-closed-form/1"].estimator_config == ClosedFormConfig(min_baseline_m=20.0)
    assert {ftl[f"drift-{est}/1"].estimator_config for est in ("none", "ekf", "fg-isam2")} == {None}
    assert (ftl["dead-zone-60s-loiter"].follower.max_prediction_s, ftl["dead-zone-60s"].follower.max_prediction_s) == (
        0.0,
        180.0,
    )


def test_a_short_drift_run_reports_its_relative_error() -> None:
    runs = ftl_bench.cases(duration_s=120.0, seeds=(1,))
    stats = statistics([fly(runs["drift-fg-isam2/1"])])
    assert set(stats) >= STAT_KEYS | {"max_relative_error_m", "mean_relative_error_m", "rms_relative_error_m"}
    assert stats["mean_relative_error_m"] <= stats["rms_relative_error_m"] <= stats["max_relative_error_m"]
    assert 0.0 <= stats["mean_relative_error_m"] <= stats["max_relative_error_m"] < 20.0


def test_statistics_pool_seeds_and_count_collision_episodes() -> None:
    def flight(sep: list[float], messages: int) -> Flight:
        return Flight(
            separation_m=np.array(sep), relative_error_m=np.array([math.nan, 1.0, 3.0]), messages=messages,
            bytes_sent=32 * messages, hours=0.5, status_requests=2, range_requests=3, procedures=1, d_min_m=8.0,
            wall_s=0.1, series={},
        )  # fmt: skip

    # Below d_min / 2 = 4 m: one episode in the first flight (two samples), two in the second.
    stats = statistics([flight([10.0, 3.0, 3.5, 9.0], 30), flight([2.0, 9.0, 1.0, 12.0], 60)])
    assert stats["collisions"] == 3
    assert (stats["min_m"], stats["max_m"]) == (1.0, 12.0)
    assert stats["mean_m"] == pytest.approx(49.5 / 8.0)
    assert stats["messages_per_hour"] == pytest.approx(90.0)
    assert stats["bytes_per_hour"] == pytest.approx(32 * 90.0)
    assert (stats["status_requests"], stats["range_requests"], stats["procedures"], stats["seeds"]) == (4, 6, 2, 2)
    assert (stats["max_relative_error_m"], stats["mean_relative_error_m"]) == (3.0, 2.0)


def fake_runs() -> dict[str, dict[str, Any]]:
    names = ["perfect-comms", "dead-zone-60s", "dead-zone-60s-loiter", *(f"drift-{e}" for e in ftl_bench.ESTIMATORS)]
    series = {"t": [0.0, 5.0, 10.0], "sep": [20.0, 15.0, 12.0], "err": [1.0, 2.0, 1.5], "lv_n": [0.0, 7.5, 15.0],
              "lv_e": [0.0, 0.0, 0.0], "fv_n": [-20.0, -7.5, 3.0], "fv_e": [0.0, 0.0, 0.0]}  # fmt: skip
    runs: dict[str, dict[str, Any]] = {}
    for i, name in enumerate(names):
        stats: dict[str, Any] = {"mean_m": 15.0 + i, "sd_m": 3.0, "min_m": 12.0, "max_m": 20.0, "collisions": 0,
                                 "messages_per_hour": 100.0}  # fmt: skip
        if name.startswith("drift-"):
            stats["max_relative_error_m"] = 2.0
        runs[name] = {"stats": stats, "series": series}
    return runs


def test_write_produces_the_four_files(tmp_path: Path) -> None:
    out = tmp_path / "results"
    runs = fake_runs()
    ftl_bench.write(runs, out)
    assert sorted(p.name for p in out.iterdir()) == ["ftl.json", "ftl.md", "ftl.png", "ftl_series.json"]
    assert json.loads((out / "ftl.json").read_text()) == {n: r["stats"] for n, r in runs.items()}
    assert json.loads((out / "ftl_series.json").read_text())["perfect-comms"]["sep"] == [20.0, 15.0, 12.0]
    md = (out / "ftl.md").read_text()
    assert md.startswith("# Follow-the-leader in closed loop")
    assert "17.7 / 3.8 / 8.3 / 22.8" in md  # the thesis's perfect-comms numbers in the table
    assert "drift-fg-isam2" in md
    assert (out / "ftl.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_write_adds_the_monte_carlo_file_and_section(tmp_path: Path) -> None:
    flight = Flight(np.array([10.0, 9.0]), np.array([1.0, 1.0]), messages=4, bytes_sent=128, hours=2.0,
                    status_requests=0, range_requests=0, procedures=0, d_min_m=8.0, wall_s=1.0,
                    series={})  # fmt: skip
    mc = ftl_montecarlo.summarise([ftl_montecarlo.draw(0, 7600.0)], [flight])
    mc.update({"estimator": "fg-isam2", "frame": "micromodem32", "draw_seed": ftl_montecarlo.DRAW_SEED})
    ftl_bench.write(fake_runs(), tmp_path, mc)
    assert json.loads((tmp_path / "ftl_montecarlo.json").read_text())["collisions"] == 0
    md = (tmp_path / "ftl.md").read_text()
    assert "## Monte Carlo: 1 missions, 2 h (fg-isam2, micromodem32 frames)" in md
    assert f"the 95 % upper bound on the rate is {ftl_montecarlo.rate_upper_bound(0, 2.0):.4f} per hour" in md
    assert "64 bytes per hour" in md

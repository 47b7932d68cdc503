"""benchmarks.fleet_bench: a shortened fleet run, through ``coopnav smooth --fleet``, gives both cases and the files."""

from __future__ import annotations

import json
from pathlib import Path

from tolerances import Z_MONTE_CARLO

from benchmarks import fleet_bench
from coopnav.models.drift import DriftPrior
from sim.scenario import load_scenario


def test_a_short_fleet_run_scores_both_cases_and_writes_its_files(tmp_path: Path) -> None:
    results = fleet_bench.measure(duration_s=120.0)
    fleet, pair = results["cases"]["fleet-8"], results["cases"]["pair"]
    assert (fleet["vehicles"], pair["vehicles"]) == (8, 2)
    assert len(fleet["per_vehicle"]) == 8
    assert set(pair["per_vehicle"]) == set(fleet_bench.PAIR)
    # 121 DR samples (1 Hz, both ends) per vehicle.
    assert (fleet["dr_samples"], pair["dr_samples"]) == (8 * 121, 2 * 121)
    assert fleet["ranges_used"] == fleet["ranges_in_log"] > 20
    # Every vehicle's odometry scale found in a joint solve at the batch's end, reported beside the simulator's: in two
    # minutes the ranges barely see it, so its sigma is at most its prior's (0.2 %) and above nothing.
    prior = DriftPrior().scale_error_sigma
    true = {v.name: v.nav_error.speed_scale_error for v in load_scenario(fleet_bench.SCENARIO).vehicle}
    for name, s in fleet["per_vehicle"].items():
        assert 0.0 < s["scale_sigma"] <= prior
        assert abs(s["scale_est"]) < Z_MONTE_CARLO * prior
        assert s["scale_true"] == true[name]
    # The command's path: a pair track per ranged pair (in two minutes not all 28 of the eight), one for two.
    assert 1 < fleet["pairs_ranged"] <= 8 * 7 // 2
    assert pair["pairs_ranged"] == 1
    assert fleet["cli_wall_s"] > fleet["wall_s"] + fleet["pairs_s"]
    # Both are the process's high-water mark: on this 2-minute log reading may set it, smoothing not pass it.
    assert fleet["peak_mb"] >= fleet["log_loaded_mb"] > 0.0
    fleet_bench.write(results, tmp_path)
    assert json.loads((tmp_path / "fleet.json").read_text())["cases"]["pair"]["vehicles"] == 2
    assert "Eight vehicles:" in (tmp_path / "fleet.md").read_text()

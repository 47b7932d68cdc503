"""benchmarks.ftl_convoy: the convoy runs, every pair's separation, and the bench's convoy section."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_ftl_bench import fake_runs

from benchmarks import ftl_bench, ftl_convoy
from benchmarks.ftl_convoy import FleetFlight
from coopnav.parallel import ParallelConfig


def test_cases_names_and_the_two_vehicle_case() -> None:
    runs = ftl_convoy.cases(duration_s=300.0, seeds=(1, 2))
    assert list(runs) == ["convoy-3/1", "convoy-3/2", "convoy-3-pair/1", "convoy-3-pair/2", "formation-4/1",
                          "formation-4/2"]  # fmt: skip
    assert {r.simulation.duration_s for r in runs.values()} == {300.0}
    assert [runs[f"convoy-3-pair/{s}"].simulation.seed for s in (1, 2)] == [1, 2]
    pair, convoy = runs["convoy-3-pair/1"], runs["convoy-3/1"]
    assert [v.name for v in pair.vehicle] == ["lv", "fv1"]
    lv, fv1 = pair.vehicle
    assert lv.leader is not None
    assert fv1.ftl is not None
    assert (lv.leader.followers, fv1.ftl.followers, fv1.ftl.neighbours) == (("fv1",), (), ())
    # Everything else is the convoy's: the same vehicles' drift, planner and channel.
    convoy_fv1 = convoy.vehicle[1]
    assert convoy_fv1.ftl is not None
    assert (fv1.nav_error, fv1.ftl.follower, pair.modem) == (convoy_fv1.nav_error, convoy_fv1.ftl.follower,
                                                             convoy.modem)  # fmt: skip


@pytest.fixture(scope="module")
def short_convoy() -> dict[str, dict[str, Any]]:
    # 10 minutes: the start, two raster lines and the U-turn between them (measured 6 s wall each).
    return ftl_convoy.measure(duration_s=600.0, seeds=(1,), parallel=ParallelConfig(executor="serial"))


def test_a_short_convoy_keeps_the_lv_clear_of_both_followers(short_convoy: dict[str, dict[str, Any]]) -> None:
    convoy, pair = short_convoy["convoy-3"], short_convoy["convoy-3-pair"]
    assert set(convoy["pairs"]) == {"lv-fv1", "lv-fv2", "fv1-fv2"}
    for key in ("lv-fv1", "lv-fv2"):
        st = convoy["pairs"][key]
        # Measured seed 1: mins 14.5 (lv-fv1), 25.7 m (lv-fv2).
        assert st["min_m"] >= st["d_min_m"], key
        assert (st["below_d_min_s"], st["collisions"]) == (0.0, 0)
    followed = {k for k, st in convoy["pairs"].items() if st["followed"]}
    assert followed == {"lv-fv1", "fv1-fv2"}
    # fv1's mean from the LV within 30 % of the two-vehicle case's (measured 40.9 against 41.5 m: 0.98).
    assert abs(convoy["pairs"]["lv-fv1"]["mean_vs_pair"] - 1.0) <= ftl_convoy.MEAN_WITHIN
    assert "mean_vs_pair" not in convoy["pairs"]["lv-fv2"]
    # The chain's cost: fv1's and fv2's reports to each other (measured 870 against 198 packets per hour).
    assert 2.0 * pair["messages_per_hour"] <= convoy["messages_per_hour"] <= 5.0 * pair["messages_per_hour"]


@pytest.mark.xfail(
    strict=True,
    reason="open in issue 16: since the held estimate (the settled start's best placement while it holds the "
    "ranges back, h-foreign5) replaced the DR prior, fv2 closes on fv1 on the first leg of seed 1: 2.39 m at "
    "t = 274 s, 12 s below d_min (the convoy branch alone: 8.9 m at t = 503 s)",
)
def test_a_short_convoy_keeps_fv2_clear_of_fv1_from_the_start(short_convoy: dict[str, dict[str, Any]]) -> None:
    st = short_convoy["convoy-3"]["pairs"]["fv1-fv2"]
    assert st["min_m"] >= st["d_min_m"]  # measured 8.9 m (issue 16: the U-turns are still close)
    assert abs(st["mean_vs_pair"] - 1.0) <= ftl_convoy.MEAN_WITHIN


def test_a_short_formation_keeps_every_pair_clear(short_convoy: dict[str, dict[str, Any]]) -> None:
    formation = short_convoy["formation-4"]
    assert len(formation["pairs"]) == 10  # five vehicles
    for key, st in formation["pairs"].items():
        # Measured the least 20.3 m (fv3-fv4: 0.78 m before the one astern gave way to the one
        # ahead by the two corrections' uncertainty, issue 16), then 18.4 m (fv1-fv2).
        assert st["min_m"] >= st["d_min_m"], key
        assert st["collisions"] == 0
    # Its sides never cross: fv2 (50 m to starboard) and fv3 (25 m to port) stay the LV's width apart.
    assert formation["pairs"]["fv2-fv3"]["min_m"] >= 50.0  # measured 76.5 m
    assert {k for k, st in formation["pairs"].items() if st["followed"]} == {f"lv-fv{i}" for i in range(1, 5)}


def fleet(sep: dict[str, list[float]]) -> FleetFlight:
    return FleetFlight({k: np.array(v) for k, v in sep.items()}, dict.fromkeys(sep, 8.0), ("lv-fv",), 1.0,
                       messages=10, bytes_sent=320, hours=0.5, wall_s=0.1)  # fmt: skip


def test_statistics_pool_seeds_per_pair_and_rate_the_followers() -> None:
    # Below d_min / 2 = 4 m: one episode in the first flight, one in the second; below 8 m: 3 samples.
    stats = ftl_convoy.statistics([fleet({"lv-fv": [10.0, 3.0, 9.0]}), fleet({"lv-fv": [2.0, 7.0, 12.0]})])
    st = stats["pairs"]["lv-fv"]
    assert (st["collisions"], st["below_d_min_s"], st["min_m"], st["max_m"]) == (2, 3.0, 2.0, 12.0)
    assert st["mean_m"] == pytest.approx(43.0 / 6.0)
    assert (stats["messages_per_hour"], stats["bytes_per_hour"], stats["seeds"]) == (20.0, 640.0, 2)
    runs = {"convoy-3": {"pairs": {"lv-fv1": {"mean_m": 26.0, "followed": True},
                                   "lv-fv2": {"mean_m": 50.0, "followed": False}}},
            "convoy-3-pair": {"pairs": {"lv-fv1": {"mean_m": 20.0, "followed": True}}}}  # fmt: skip
    rated = ftl_convoy.with_ratios(runs)
    assert rated["convoy-3"]["pairs"]["lv-fv1"]["mean_vs_pair"] == pytest.approx(1.3)
    assert "mean_vs_pair" not in rated["convoy-3"]["pairs"]["lv-fv2"]


def test_write_adds_the_convoy_entry_and_section(tmp_path: Path) -> None:
    convoy = {"convoy-3": ftl_convoy.statistics([fleet({"lv-fv": [10.0, 9.0]})])}
    ftl_bench.write(fake_runs(), tmp_path, convoy=convoy)
    written = json.loads((tmp_path / "ftl.json").read_text())
    assert written["convoy"]["convoy-3"]["pairs"]["lv-fv"]["min_m"] == 9.0
    md = (tmp_path / "ftl.md").read_text()
    assert "## Convoys and formations" in md
    assert "convoy-3  lv-fv   9.500  0.500  9.000  10.000          0.000           0" in md

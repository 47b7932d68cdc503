"""Tests for benchmarks.ekf_noise_bench: both settings on every case, figures from the seeds' runs."""

from __future__ import annotations

import json

import pytest

from benchmarks import ekf_noise_bench
from coopnav.parallel import ParallelConfig


@pytest.fixture(scope="module")
def measured() -> dict[str, object]:
    seeds = {"noise-x10": 1, "sim-correction": 1}
    return ekf_noise_bench.measure(ParallelConfig(executor="serial"), seeds, duration_s=900.0)


def test_ranges_ten_times_noisier_than_stated_are_used_once_the_sigma_adapts(measured: dict[str, object]) -> None:
    x10 = measured["results"]["noise-x10"]  # type: ignore[index]
    assert x10["stated"]["factor_max"] == 1.0  # adaptation off: the stated sigma throughout
    # At the stated sigma most of them fail the gate; adapted, nearly all pass (a 0.1 % gate).
    assert x10["stated"]["used_fraction"] < 0.5
    assert x10["adapted"]["used_fraction"] > 0.95
    assert x10["adapted"]["factor_median"] > 3.0


def test_the_table_has_a_row_per_case_and_setting(measured: dict[str, object]) -> None:
    rows = ekf_noise_bench.table_rows(measured["results"])  # type: ignore[arg-type]
    assert [(r["case"], r["sigma"]) for r in rows] == [
        ("noise-x10", "stated"), ("noise-x10", "adapted"), ("sim-correction", "stated"), ("sim-correction", "adapted"),
    ]  # fmt: skip
    assert json.loads(json.dumps(measured))["seeds"] == {"noise-x10": 1, "sim-correction": 1}  # JSON-clean

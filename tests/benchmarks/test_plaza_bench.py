"""Smoke test of benchmarks.plaza_bench on truncated Plaza data: structure, files, FG beats DR."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks import plaza_bench
from benchmarks.cli import load_runner

ROWS = 1500  # Plaza1's first 300 s, Plaza2's first 150 s: over the 150-range warm-up on both
ONLY = ("dr", "ekf-bias", "fg-batch-bias", "fg-isam2-bias", "fg-batch-defaults")


@pytest.fixture(scope="module")
def measured() -> tuple[dict[str, dict[str, dict[str, float]]], dict[str, object]]:
    return plaza_bench.measure(max_rows=ROWS, only=ONLY)


def test_structure_and_fg_beats_dr(measured: tuple[dict[str, dict[str, dict[str, float]]], dict[str, object]]) -> None:
    results, _ = measured
    assert set(results) == {"plaza1", "plaza2"}
    for per in results.values():
        assert tuple(per) == ONLY
        for numbers in per.values():
            assert set(numbers) == {"rmse_m", "max_m", "wall_s"}
            assert 0.0 <= numbers["rmse_m"] <= numbers["max_m"]
        assert per["fg-batch-bias"]["rmse_m"] < per["dr"]["rmse_m"]
        assert per["fg-isam2-bias"]["rmse_m"] <= 1.1 * per["fg-batch-bias"]["rmse_m"]
        # No settings at all (calibrated, with a range scale): still better than DR on the short stretch.
        assert per["fg-batch-defaults"]["rmse_m"] < per["dr"]["rmse_m"]


def test_write(measured: tuple[dict[str, dict[str, dict[str, float]]], dict[str, object]], tmp_path: Path) -> None:
    results, extras = measured
    plaza_bench.write(results, extras, tmp_path)
    assert json.loads((tmp_path / "plaza.json").read_text()) == json.loads(json.dumps(results))
    md = (tmp_path / "plaza.md").read_text()
    assert "fg-batch-bias" in md
    assert "Quirks handled: plaza1" in md
    assert (tmp_path / "plaza.png").read_bytes().startswith(b"\x89PNG")


def test_registered() -> None:
    assert load_runner("plaza") is plaza_bench.run
    assert set(plaza_bench.estimators()) >= {
        "dr",
        "ekf",
        "fg-batch",
        "fg-isam2",
        "fg-batch-bias",
        "fg-isam2-bias",
        "fg-batch-defaults",
    }

"""Tests for benchmarks.robustness_selection: a reproducible part of the robustness benchmark, named as such."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks import cli as bench_cli
from benchmarks import robustness_bench, robustness_cases
from benchmarks.options import BenchOptions
from benchmarks.robustness_selection import Selection
from coopnav.cli.main import main
from coopnav.errors import ConfigError


def test_a_stride_prime_to_the_bearings_keeps_every_offset_and_walks_the_bearings() -> None:
    specs = robustness_cases.specs()
    picked = Selection.of(["raster", "straight"], 7).pick(specs)
    # The benchmark's order, not the command line's; 41 cases a path group: indices 0, 7, ..., 35.
    assert [s.group for s in picked] == ["straight"] * 6 + ["raster"] * 6
    straight = picked[:6]
    assert [s.offset_m for s in straight] == list(robustness_cases.OFFSETS_M)
    assert [s.bearing_deg for s in straight] == [0.0, 270.0, 225.0, 180.0, 135.0, 90.0]
    # The same cases with the same seeds on every run.
    assert picked == Selection.of(["straight", "raster"], 7).pick(robustness_cases.specs())


def test_the_default_selection_is_the_whole_benchmark() -> None:
    specs = robustness_cases.specs()
    whole = Selection.of(None, None)
    assert whole.pick(specs) == specs
    assert whole.describe(len(specs), len(specs))["whole"] is True
    part = Selection.of(None, 7)
    described = part.describe(len(part.pick(specs)), len(specs))
    assert described == {"whole": False, "groups": list(robustness_cases.GROUPS), "stride": 7, "cases": 22,
                         "of": len(specs)}  # fmt: skip
    line = robustness_bench.selection_line({"selection": described})
    assert line.startswith("**A part of the benchmark, not its whole result**: 22 of its 143 cases")
    assert "--stride 7" in line
    assert robustness_bench.selection_line({"selection": whole.describe(143, 143)}).startswith("The whole")


@pytest.mark.parametrize(
    ("groups", "stride", "match"),
    [(["turnin"], 1, "'turnin' is not a robustness group"), ([], 1, "groups: empty"), (None, 0, "stride")],
)
def test_a_bad_selection_names_the_value(groups: list[str] | None, stride: int, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        Selection.of(groups, stride)


def test_the_command_line_hands_the_groups_and_the_stride_to_the_runner(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    seen: list[BenchOptions] = []

    def runner(out_dir: Path, options: BenchOptions) -> int:
        seen.append(options)
        return 0

    monkeypatch.setattr(bench_cli, "load_runner", lambda name: runner)
    argv = ["bench", "robustness", "--out", str(tmp_path), "--groups", "turning, raster", "--stride", "7"]
    assert main(argv) == 0
    assert (seen[0].groups, seen[0].stride) == (("turning", "raster"), 7)
    assert main(["bench", "robustness", "--out", str(tmp_path)]) == 0
    assert (seen[1].groups, seen[1].stride) == (None, None)

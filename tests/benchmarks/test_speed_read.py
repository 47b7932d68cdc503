"""benchmarks.speed_read: the reading step alone, two trees alternated (structure and counts, no timing assertions)."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks import speed_read
from benchmarks.speed_logs import LogSpec, generate
from benchmarks.speed_plain import write_bag

#: Six minutes, two vehicles: 361 DR and truth samples each, a range every 15 s.
TINY = LogSpec(hours=0.1)
ROOT = Path(__file__).resolve().parents[2]


def test_both_trees_read_every_record_of_the_bag_in_each_round(tmp_path: Path) -> None:
    bag = tmp_path / "tiny.bag"
    written = write_bag(generate(TINY).stream(truth=True), bag)
    # Only coopnav's reader imported first (the bench's imports, GTSAM and all, take seconds per child).
    got = speed_read.alternated(ROOT, ROOT, bag, rounds=2, preload="coopnav.io.log")
    assert got["messages"] == written == 4 * 361 + 24  # both vehicles' DR and truth, the ranges
    assert got["rounds"] == 2
    for key in ("old_wall_s", "new_wall_s", "old_cpu_s", "new_cpu_s", "ratio_wall", "ratio_cpu"):
        assert got[key] > 0.0, key
    assert got["new_msg_s"] == pytest.approx(got["messages"] / got["new_wall_s"], rel=1e-12)


def test_no_rounds_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"rounds=0: give at least 1"):
        speed_read.alternated(ROOT, ROOT, tmp_path / "none.bag", rounds=0)


def test_the_command_wants_bags_or_a_directory_to_write_them_to(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        speed_read.main([str(ROOT), str(ROOT)])
    assert "give bags to read, or --write DIR" in capsys.readouterr().err

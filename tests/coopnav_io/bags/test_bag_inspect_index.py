"""``coopnav inspect`` on a ROS1 bag from its index (counts, spans, first messages) equals reading every message."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from conftest import ForeignBag

from coopnav.cli.main import main
from coopnav.io.bags import BagWriter, ros1raw, survey
from coopnav.io.bags.survey import survey_bag
from coopnav.messages import NavSample, RangeMeasurement


def _slow(monkeypatch: pytest.MonkeyPatch) -> None:
    """Take the survey off the index: every message's time read through rosbags, first messages too."""
    monkeypatch.setattr(survey, "_indexed_spans", lambda reader: None)
    monkeypatch.setattr(survey, "ros1_raw", lambda *args, **kw: None)


def _inspect(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert main(["inspect", *args]) == 0
    return capsys.readouterr().out


def test_the_foreign_bag_surveys_alike_both_ways(
    foreign_bag: Callable[[str], ForeignBag], foreign_map: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    bag = foreign_bag("bag")
    fast, fast_out = survey_bag(bag.path), _inspect(capsys, str(bag.path), "--topics", str(foreign_map), "--screen")
    _slow(monkeypatch)
    slow, slow_out = survey_bag(bag.path), _inspect(capsys, str(bag.path), "--topics", str(foreign_map), "--screen")
    assert fast == slow
    assert {s.topic: s.count for s in fast.topics}["/auv2/nav/odom"] == len(bag.odometry["/auv2/nav/odom"])
    assert fast.frame_ids == {t: rows[0][2] for t, rows in bag.odometry.items()}
    assert fast_out == slow_out
    assert "rejected" in fast_out  # the screening's report is in both: the bag's bad ranges


def test_a_coopnav_bag_of_many_chunks_surveys_alike_both_ways(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "run.bag"
    with BagWriter(path, {}) as writer:
        for k in range(3000):  # ~2 MB of Odometry: more than one of the writer's chunks
            t = 0.1 * (k // 2)  # the two vehicles' samples tie in time
            writer.write(NavSample(t, ("lv", "fv")[k % 2], float(k), 1.0, 2.0, 0.5, 1.5))
            if k % 100 == 0:
                writer.write(RangeMeasurement(t, "fv", "lv", 50.0 + k, 1.0))
    chunks = _count_chunk_reads(monkeypatch)
    indexed = _inspect(capsys, str(path))
    assert chunks == []  # the index, the first poses and nothing else: no chunk read whole
    assert "the map's 3 topics hold 3030 messages (the bag's index; none decoded)" in indexed
    fast, fast_out = survey_bag(path), _inspect(capsys, str(path), "--screen")
    assert len(chunks) == 1  # the survey's modem ids and the screening share one read of the chunks
    _slow(monkeypatch)
    slow, slow_out = survey_bag(path), _inspect(capsys, str(path), "--screen")
    assert fast == slow
    assert {s.topic: s.count for s in fast.topics}["/coopnav/fv/dr"] == 1500
    assert fast_out == slow_out
    assert "read 3030 records: 3000 NavSample, 30 RangeMeasurement" in fast_out
    assert indexed.splitlines()[:-2] == fast_out.splitlines()[:-2]


def _count_chunk_reads(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Every whole-chunk read of ros1raw, as the number of chunks it read."""
    calls: list[int] = []
    real = ros1raw._chunks

    def counted(bio: Any, positions: Any, chunks: Any) -> Any:
        calls.append(len(positions))
        return real(bio, positions, chunks)

    monkeypatch.setattr(ros1raw, "_chunks", counted)
    return calls

"""A ROS2 bag's survey from its storage's index (MCAP message indexes, SQLite aggregates) equals a full read."""

from __future__ import annotations

from pathlib import Path

import pytest
from chunked_bag import N_SAMPLES, RANGE_EVERY, mcap_index, write_chunked

from coopnav.io.bags import survey
from coopnav.io.bags.bagfile import open_bag
from coopnav.io.bags.ros2index import ros2_spans
from coopnav.io.bags.survey import read_modem_ids, survey_bag

NS = 1_000_000_000


def _read_every_message(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(survey, "_indexed_spans", lambda reader: None)


@pytest.mark.parametrize("fmt", ["db3", "mcap"])
def test_the_index_gives_the_counts_and_spans_of_reading_every_message(
    tmp_path: Path, fmt: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_chunked(tmp_path / fmt / f"run.{fmt}")
    with open_bag(path) as reader:
        (bag,) = reader.readers
        spans = ros2_spans(bag)
    last_ns = round(0.1 * ((N_SAMPLES - 1) // 2) * NS)
    assert spans is not None
    assert spans["/coopnav/fv/dr"] == (N_SAMPLES // 2, 0, last_ns)
    last_range = round(0.1 * (((N_SAMPLES - 1) // RANGE_EVERY * RANGE_EVERY) // 2) * NS)
    assert spans["/coopnav/ranges"] == (N_SAMPLES // RANGE_EVERY, 0, last_range)
    fast = survey_bag(path)
    _read_every_message(monkeypatch)
    assert survey_bag(path) == fast
    assert dict(fast.modem_ids) == {"/coopnav/ranges": (1, 2)}  # the writer's modem ids of fv and lv
    assert read_modem_ids(path, ["/coopnav/ranges"]) == {"/coopnav/ranges": (1, 2)}


def test_an_mcap_message_index_not_as_written_falls_back_to_reading_every_message(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_chunked(tmp_path / "mcap" / "run.mcap")
    storage_file, _, offset = mcap_index(path)
    data = bytearray(storage_file.read_bytes())
    assert data[offset] == 0x07  # a message index record's op
    data[offset] = 0x0F  # now a record of another kind where the index should be
    storage_file.write_bytes(bytes(data))
    with open_bag(path) as reader:
        (bag,) = reader.readers
        assert ros2_spans(bag) is None
    fast = survey_bag(path)
    _read_every_message(monkeypatch)
    assert survey_bag(path) == fast
    assert {s.topic: s.count for s in fast.topics}["/coopnav/lv/dr"] == N_SAMPLES // 2

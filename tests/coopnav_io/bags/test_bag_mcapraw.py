"""An MCAP bag's messages cut from its chunks by the message index equal rosbags' reading, order and bytes."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from chunked_bag import N_SAMPLES, RANGE_EVERY, mcap_index, write_chunked

from coopnav.io.bags import mcapraw, reader
from coopnav.io.bags.bagfile import open_bag
from coopnav.io.bags.mcapraw import mcap_raw
from coopnav.io.bags.reader import raw_messages, read_bag


def _through_rosbags(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(reader, "mcap_raw", lambda *args: None)


@pytest.mark.parametrize("topics", [None, ("/coopnav/ranges", "/coopnav/fv/dr")])
def test_the_messages_are_rosbags_own_in_its_order(
    tmp_path: Path, topics: tuple[str, ...] | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_chunked(tmp_path / "run.mcap")
    assert mcap_index(path)[1] > 1
    with open_bag(path) as r:
        wanted = [c for c in r.connections if topics is None or c.topic in topics]
        fast = mcap_raw(r, wanted)
        _through_rosbags(monkeypatch)
        slow = raw_messages(r, path, wanted)
    assert fast is not None
    expected = N_SAMPLES // 2 + N_SAMPLES // RANGE_EVERY if topics else N_SAMPLES + N_SAMPLES // RANGE_EVERY + 2
    assert len(fast.ns) == len(slow.ns) == expected
    np.testing.assert_array_equal(fast.conn, slow.conn)
    np.testing.assert_array_equal(fast.ns, slow.ns)
    assert list(fast.raws) == list(slow.raws)


def test_an_index_that_disagrees_with_its_records_is_left_to_rosbags(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_chunked(tmp_path / "run.mcap")
    storage_file, _, at = mcap_index(path)
    data = bytearray(storage_file.read_bytes())
    first_time = at + 1 + 8 + 2 + 4  # the first (log_time, offset) pair of the chunk's first message index
    (t,) = struct.unpack_from("<Q", data, first_time)
    struct.pack_into("<Q", data, first_time, t + 1)  # the index now says another time than its record
    storage_file.write_bytes(bytes(data))
    with open_bag(path) as r:
        assert mcap_raw(r, list(r.connections)) is None
    log = read_bag(path)
    _through_rosbags(monkeypatch)
    assert read_bag(path).records == log.records
    assert len(log.records) == N_SAMPLES + N_SAMPLES // RANGE_EVERY


def test_each_connections_first_message_decompresses_only_its_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_chunked(tmp_path / "run.mcap")
    chunks = mcap_index(path)[1]
    decompressed: list[int] = []
    real = mcapraw._chunk_data

    def counted(bio: Any, chunk: Any) -> bytes:
        decompressed.append(chunk.chunk_start_offset)
        return real(bio, chunk)

    monkeypatch.setattr(mcapraw, "_chunk_data", counted)
    with open_bag(path) as r:
        for conn in r.connections:
            decompressed.clear()
            first = mcap_raw(r, [conn], first_only=True)
            assert first is not None
            _, ns, raw = next(iter(r.messages(connections=[conn])))
            assert first.ns.tolist() == [ns]
            assert list(first.raws) == [bytes(raw)]
            assert len(decompressed) == 1 < chunks

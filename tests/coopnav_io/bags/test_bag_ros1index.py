"""A ROS1 bag's index read as arrays (coopnav.io.bags.ros1index) against rosbags' own reader: same entries, order."""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag1 import ReaderError
from rosbags.rosbag1 import Writer as Writer1

from coopnav.io.bags import BagWriter
from coopnav.io.bags.bagfile import BagError, open_bag
from coopnav.io.bags.ros1index import IndexedReader
from coopnav.messages import NavSample, RangeMeasurement

N = 300
#: Bytes per chunk before the writer starts another: small, so the bag has many chunks.
SMALL_CHUNK = 4096


def _bag(tmp_path: Path) -> Path:
    """A coopnav bag of three DR topics whose stamps tie (three samples share each), re-packed in many chunks."""
    src = tmp_path / "one.bag"
    with BagWriter(src, {}) as writer:
        for k in range(N):
            t = 0.5 * (k // 3)
            writer.write(NavSample(t, ("lv", "fv", "x")[k % 3], float(k), 0.0, 1.0, 0.0, 1.0))
            if k % 25 == 0:
                writer.write(RangeMeasurement(t, "fv", "lv", 100.0 + k, 1.0))
    path = tmp_path / "many.bag"
    with open_bag(src) as reader:
        out = Writer1(path)
        out.chunk_threshold = SMALL_CHUNK
        out.open()
        conns = {c.id: out.add_connection(c.topic, c.msgtype, typestore=reader.typestore) for c in reader.connections}
        # Every DR message twice at its stamp on one connection: ties inside a connection too.
        for conn, ns, raw in reader.messages():
            out.write(conns[conn.id], ns, raw)
            if conn.topic.endswith("fv/dr"):
                out.write(conns[conn.id], ns, raw + b"")
        out.close()
    return path


def test_the_tables_hold_what_rosbags_indexes_hold_in_its_order(tmp_path: Path) -> None:
    path = _bag(tmp_path)
    with Reader1(path) as plain, IndexedReader(str(path)) as fast:
        assert len(plain.chunk_infos) > 10  # many chunks: entries of one connection across them
        assert [(c.id, c.topic, c.msgcount) for c in fast.connections] == [
            (c.id, c.topic, c.msgcount) for c in plain.connections
        ]
        for c in plain.connections:
            expect = [(e.time, e.chunk_pos, e.offset) for e in plain.indexes[c.id]]
            assert [tuple(row) for row in fast.tables[c.id].tolist()] == expect
            assert fast.indexes[c.id] == plain.indexes[c.id]  # rosbags' lists, made when asked for
        got = [(c.id, ns, raw) for c, ns, raw in fast.messages()]
        assert got == [(c.id, ns, raw) for c, ns, raw in plain.messages()]


def test_a_count_the_chunk_infos_do_not_list_is_a_bag_error(tmp_path: Path) -> None:
    path = _bag(tmp_path)
    with Reader1(path) as plain:
        info = plain.chunk_infos[0]
        index_at = plain.chunks[info.pos].datapos + plain.chunks[info.pos].datasize
    data = bytearray(path.read_bytes())
    # The first index data record after the first chunk: its 'count' field, one more than it says.
    at = data.index(b"count=", index_at) + len(b"count=")
    data[at] += 1
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match="corrupt or truncated"), open_bag(path):
        pass


def test_a_bag_the_arrays_cannot_index_is_read_by_rosbags_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _bag(tmp_path)
    with open_bag(path) as reader:
        expect = [(c.id, ns, raw) for c, ns, raw in reader.messages()]

    def refuse(self: IndexedReader) -> None:
        raise ReaderError("not an index these arrays read")

    monkeypatch.setattr(IndexedReader, "open", refuse)
    with open_bag(path) as reader:
        assert not isinstance(reader.readers[0], IndexedReader)
        assert [(c.id, ns, raw) for c, ns, raw in reader.messages()] == expect

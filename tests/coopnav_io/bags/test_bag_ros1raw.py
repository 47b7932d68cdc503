"""ROS1 messages cut straight from the chunks (coopnav.io.bags.ros1raw) against rosbags: same bytes, same order."""

from __future__ import annotations

from collections.abc import Callable
from io import BufferedIOBase
from pathlib import Path

import numpy as np
import pytest
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Writer as Writer1

from coopnav.io.bags import BagWriter, ros1raw
from coopnav.io.bags.bagfile import open_bag
from coopnav.io.bags.ros1index import IndexedReader
from coopnav.io.bags.ros1raw import ros1_raw
from coopnav.messages import NavSample, RangeMeasurement

N = 300


def _coopnav_bag(path: Path) -> Path:
    with BagWriter(path, {}) as writer:
        for k in range(N):
            t = 0.5 * (k // 3)  # three samples share each stamp: ties across connections
            writer.write(NavSample(t, ("lv", "fv", "x")[k % 3], float(k), 0.0, 1.0, 0.0, 1.0))
            if k % 25 == 0:
                writer.write(RangeMeasurement(t, "fv", "lv", 100.0 + k, 1.0))
    return path


def _same_as_rosbags(path: Path, subset: Callable[[list], list]) -> int:  # type: ignore[type-arg]
    with open_bag(path) as reader:
        wanted = subset(list(reader.connections))
        got = ros1_raw(reader, wanted)
        assert got is not None
        expect = list(reader.messages(connections=wanted))
        assert [wanted[k].id for k in got.conn.tolist()] == [c.id for c, _, _ in expect]
        assert got.ns.tolist() == [ns for _, ns, _ in expect]
        assert list(got.raws) == [bytes(raw) for _, _, raw in expect]
        return len(expect)


@pytest.mark.parametrize("order", ["as listed", "reversed", "some"])
def test_messages_come_out_as_rosbags_yields_them(tmp_path: Path, order: str) -> None:
    path = _coopnav_bag(tmp_path / "ties.bag")
    pick = {"as listed": lambda c: c, "reversed": lambda c: c[::-1], "some": lambda c: c[1:3]}[order]
    n = _same_as_rosbags(path, pick)
    assert n >= (N // 3 if order == "some" else N)  # one DR topic at least


@pytest.mark.parametrize("compression", [None, "bz2", "lz4"])
def test_compressed_chunks_are_decompressed_as_rosbags_does(tmp_path: Path, compression: str | None) -> None:
    src = _coopnav_bag(tmp_path / "plain.bag")
    path = tmp_path / "packed.bag"
    with open_bag(src) as reader:
        writer = Writer1(path)
        if compression is not None:
            writer.set_compression(getattr(Writer1.CompressionFormat, compression.upper()))
        writer.chunk_threshold = 4096  # many chunks
        writer.open()
        conns = {
            c.id: writer.add_connection(c.topic, c.msgtype, typestore=reader.typestore) for c in reader.connections
        }
        for conn, ns, raw in reader.messages():
            writer.write(conns[conn.id], ns, raw)
        writer.close()
    assert _same_as_rosbags(path, lambda c: c) == N + N // 25 + 2  # the records, metadata and topic map


def test_a_ros2_bag_is_left_to_rosbags(foreign_bag: Callable[[str], object]) -> None:
    bag = foreign_bag("mcap")
    with open_bag(bag.path) as reader:  # type: ignore[attr-defined]
        assert ros1_raw(reader, list(reader.connections)) is None


def test_an_offset_that_holds_no_message_record_is_left_to_rosbags(tmp_path: Path) -> None:
    path = _coopnav_bag(tmp_path / "ties.bag")
    with open_bag(path) as reader:
        bag = reader.readers[0]
        conn = reader.connections[0]
        bag.tables[conn.id][0, 2] += 1  # type: ignore[union-attr]  # the first message's offset, in the index
        assert ros1_raw(reader, [conn]) is None


WINDOW = ros1raw._WINDOW


@pytest.mark.parametrize("window", [WINDOW, 64])
def test_a_few_messages_are_read_alone_or_else_with_their_chunks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, window: int
) -> None:
    # 64 bytes hold no range record (about 200), so every window falls short and the chunks are read instead.
    monkeypatch.setattr(ros1raw, "_WINDOW", window)
    path = _coopnav_bag(tmp_path / "ties.bag")

    def ranges(conns: list[Connection]) -> list[Connection]:
        return [c for c in conns if c.topic == "/coopnav/ranges"]

    with open_bag(path) as reader:
        bag = reader.readers[0]
        assert isinstance(bag, IndexedReader)
        assert _same_as_rosbags(path, ranges) == N // 25
        got = ros1_raw(reader, ranges(list(reader.connections)))
        assert got is not None
        alone = len(got.raws.buffer) == N // 25 * window
        assert alone == (window == WINDOW)
        assert (bag.joined is None) == alone  # read whole, the chunks are kept


def _record(data: bytes, *extra: bytes) -> bytes:
    """A ROS1 message data record: its header (``op=0x02``, ``conn``, ``time``, any ``extra`` fields), its data."""
    fields = [b"op=\x02", b"conn=\x00\x00\x00\x00", b"time=" + bytes(8), *extra]
    header = b"".join(len(f).to_bytes(4, "little") + f for f in fields)
    return len(header).to_bytes(4, "little") + header + len(data).to_bytes(4, "little") + data


def _chunks(*records: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, np.ndarray]]]:
    """Chunks of records joined: the buffer, each record's offset and chunk end, each chunk's base and offsets."""
    joined, offsets, limits, per_chunk = b"", [], [], []
    for chunk in records:
        base, at = len(joined), []
        for rec in chunk:
            at.append(len(joined) - base)
            joined += rec
        offsets += [base + a for a in at]
        limits += [len(joined)] * len(chunk)
        per_chunk.append((base, np.array(at, dtype=np.int64)))
    return np.frombuffer(joined, dtype=np.uint8), np.array(offsets), np.array(limits), per_chunk


def test_every_chunk_is_cut_at_once_exactly_as_chunk_by_chunk() -> None:
    buf, offsets, limits, per_chunk = _chunks([_record(b"abc"), _record(b"")], [_record(b"defgh")])
    whole = ros1raw._cut_whole(buf, offsets, limits)
    assert whole is not None
    start, end = whole
    assert [buf[a:b].tobytes() for a, b in zip(start.tolist(), end.tolist(), strict=True)] == [b"abc", b"", b"defgh"]
    ends = [base for base, _ in per_chunk[1:]] + [len(buf)]
    by_chunk = []
    for (base, at), stop in zip(per_chunk, ends, strict=True):
        cut = ros1raw._cut(buf[base:stop], at)
        assert cut is not None
        by_chunk.append(cut)
    assert start.tolist() == [base + a for (base, _), cut in zip(per_chunk, by_chunk, strict=True) for a in cut[0]]
    assert end.tolist() == [base + b for (base, _), cut in zip(per_chunk, by_chunk, strict=True) for b in cut[1]]


def test_records_of_two_header_layouts_or_past_their_chunk_are_left_to_the_chunk_by_chunk_cut() -> None:
    # A header with one more field (another writer): not one layout, so each chunk is cut on its own.
    buf, offsets, limits, per_chunk = _chunks([_record(b"abc")], [_record(b"de", b"x=1")])
    assert ros1raw._cut_whole(buf, offsets, limits) is None
    base, at = per_chunk[1]
    cut = ros1raw._cut(buf[base:], at)
    assert cut is not None
    assert buf[base + int(cut[0][0]) : base + int(cut[1][0])].tobytes() == b"de"
    # A record that runs past its chunk's end (into the next chunk) is refused, though the buffer holds it.
    buf, offsets, limits, _ = _chunks([_record(b"abc")], [_record(b"xyz")])
    assert ros1raw._cut_whole(buf, offsets, limits) is not None
    assert ros1raw._cut_whole(buf, offsets, limits - np.array([1, 0])) is None
    assert ros1raw._cut_whole(buf, offsets, limits - np.array([0, 1])) is None


def test_uncompressed_chunks_are_the_file_mapped_and_a_chunk_past_its_end_is_read_instead(tmp_path: Path) -> None:
    path = _coopnav_bag(tmp_path / "ties.bag")
    with open_bag(path) as reader:
        got = ros1_raw(reader, list(reader.connections))
        assert got is not None
        # The messages lie in the file itself: a read-only buffer of the file's size, no copy of it.
        assert got.raws.buffer.size == path.stat().st_size
        assert not got.raws.buffer.flags.writeable
        bag = reader.readers[0]
        assert isinstance(bag, IndexedReader)
        assert isinstance(bag.bio, BufferedIOBase)
        headers = list(bag.chunks.values())
        assert ros1raw._mapped(bag.bio, headers) is not None
        past = headers[-1]._replace(datasize=path.stat().st_size)  # ends past the file's end
        assert ros1raw._mapped(bag.bio, [*headers[:-1], past]) is None
    assert _same_as_rosbags(path, lambda c: c) == N + N // 25 + 2

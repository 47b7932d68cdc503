"""An MCAP bag's raw messages straight from its chunks, in rosbags' order, without a Python call per message.

rosbags' MCAP reader parses each chunk's records one by one (a ``BytesIO`` and a
header unpacked per message, then a heap merge), several microseconds a
message. The file's message index (:func:`~coopnav.io.bags.ros2index.mcap_chunk_index`)
already says where each message record lies in its decompressed chunk, so this
decompresses each chunk once with rosbags' own ``decompress`` (which checks its
size and CRC) and cuts every message's data out with numpy: a message record
is ``op=0x05``, a ``uint64`` length, the ``uint16`` channel id, a ``uint32``
sequence, the ``uint64`` log time, the ``uint64`` publish time and the data
(the length less those 22 bytes).

The order is rosbags': by log time, ties by the chunk's place in the file, then
by the record's place in its chunk. Each record's op, channel and log time are
checked against the index; anything unexpected (a record that disagrees, a
length past the chunk's end, a storage compressed per message, more than one
storage file) returns ``None``, and the caller reads the bag through rosbags,
which reports any damage in its own words.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import BinaryIO

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.rosbag2.storage_mcap import ChunkInfo, McapReader, decompress

from coopnav.io.bags.payloads import Payloads
from coopnav.io.bags.ros1raw import RawMessages, u32_at
from coopnav.io.bags.ros2index import mcap_chunk_index, storages

_OP_MESSAGE = 0x05
_CHUNK_HEAD = 9 + 8 + 8 + 8  # op, record length, start and end times, uncompressed size: then the CRC
_RECORD_HEAD = 1 + 8  # op and record length, before a message record's body
_BODY_HEAD = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time: then the data


def _u64(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The little-endian ``uint64`` at each of some byte offsets (as ``int64``: MCAP lengths and times fit)."""
    out: np.ndarray = u32_at(buf, at) | (u32_at(buf, at + 4) << 32)
    return out


def _chunk_data(bio: BinaryIO, chunk: ChunkInfo) -> bytes:
    """One chunk's records, decompressed and checked by rosbags' ``decompress``."""
    bio.seek(chunk.chunk_start_offset + _CHUNK_HEAD)
    crc = int.from_bytes(bio.read(4), "little")
    # After the CRC: the compression's name (a uint32 length and its bytes) and the records' uint64 length.
    bio.seek(chunk.chunk_start_offset + _CHUNK_HEAD + 4 + 4 + len(chunk.compression) + 8)
    data: bytes = decompress(bio.read(chunk.compressed_size), chunk.compression, chunk.uncompressed_size, crc)
    return data


def _storage(reader: AnyReader) -> McapReader | None:
    """The bag's one MCAP storage, if it is one this reads (indexed, not compressed per message)."""
    if not reader.is2 or len(reader.readers) != 1:
        return None
    bag = reader.readers[0]
    found = storages(bag)
    if len(found) != 1 or not isinstance(found[0], McapReader) or getattr(bag, "compression_mode", None):
        return None
    storage = found[0]
    return storage if storage.chunks and storage.bio is not None else None


def _cut(buf: np.ndarray, channel: int, entries: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Where the data of one channel's message records in a decompressed chunk begin, and their lengths.

    ``None`` unless every record the index points at is a message record of that channel at
    the index's log time, inside the chunk.
    """
    at = entries["offset"].astype(np.int64)
    if int(at.max()) + _RECORD_HEAD + _BODY_HEAD > len(buf):
        return None
    length = _u64(buf, at + 1)
    body = at + _RECORD_HEAD
    ok = (buf[at] == _OP_MESSAGE) & (u32_at(buf, body) & 0xFFFF == channel) & (length >= _BODY_HEAD)
    ok &= _u64(buf, body + 6) == entries["log_time"].astype(np.int64)
    if not ok.all() or int((body + length).max()) > len(buf):
        return None
    return body + _BODY_HEAD, length - _BODY_HEAD


def _firsts(found: list[tuple[ChunkInfo, dict[int, np.ndarray]]]) -> list[tuple[ChunkInfo, dict[int, np.ndarray]]]:
    """Only each channel's first message (least log time, then chunk, then place: rosbags' order)."""
    best: dict[int, tuple[tuple[int, int, int], int, int]] = {}
    for k, (chunk, mine) in enumerate(found):
        for cid, entries in mine.items():
            j = int(np.lexsort((entries["offset"], entries["log_time"]))[0])
            key = (int(entries["log_time"][j]), chunk.chunk_start_offset, int(entries["offset"][j]))
            if cid not in best or key < best[cid][0]:
                best[cid] = (key, k, j)
    out: dict[int, dict[int, np.ndarray]] = {}
    for cid, (_, k, j) in best.items():
        out.setdefault(k, {})[cid] = found[k][1][cid][j : j + 1]
    return [(found[k][0], out[k]) for k in sorted(out)]


def mcap_raw(reader: AnyReader, wanted: Sequence[Connection], *, first_only: bool = False) -> RawMessages | None:
    """Every message of some connections of an open MCAP bag, in the order rosbags yields them.

    Args:
        reader: The open reader (one ROS2 bag).
        wanted: The connections (``AnyReader.connections``), in the order asked for.
        first_only: Only each connection's first message (found from the chunks' message
            indexes: only the chunks holding one are decompressed).

    Returns:
        The messages, or ``None`` if the bag is not one this reads (read it with rosbags).
    """
    storage = _storage(reader)
    if storage is None or storage.bio is None:
        return None
    # A storage channel is one of the wanted connections as rosbags matches them: same topic and type.
    place = {(c.topic, c.msgtype): k for k, c in enumerate(wanted)}
    channel_of = {cid: place.get((ch.topic, ch.schema)) for cid, ch in storage.channels.items()}
    parts: list[tuple[np.ndarray, ...]] = []
    datas: list[bytes] = []
    base = 0
    try:
        found: list[tuple[ChunkInfo, dict[int, np.ndarray]]] = []
        for chunk in storage.chunks:
            index = mcap_chunk_index(storage.bio, chunk)
            if index is None:
                return None
            mine = {cid: e for cid, e in index.items() if channel_of.get(cid) is not None and len(e)}
            if mine:
                found.append((chunk, mine))
        for chunk, mine in _firsts(found) if first_only else found:
            data = _chunk_data(storage.bio, chunk)
            buf = np.frombuffer(data, dtype=np.uint8)
            for cid, entries in mine.items():
                cut = _cut(buf, cid, entries)
                if cut is None:
                    return None
                n = len(entries)
                parts.append((entries["log_time"].astype(np.int64), np.full(n, chunk.chunk_start_offset),
                              entries["offset"].astype(np.int64), np.full(n, channel_of[cid]),
                              base + cut[0], cut[1]))  # fmt: skip
            datas.append(data)
            base += len(data)
    except Exception:  # any failure here is rosbags' to report, in its words
        return None
    if not parts:
        return RawMessages(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), Payloads.of([]))
    ns, chunk_at, record_at, conn, start, size = (np.concatenate([p[j] for p in parts]) for j in range(6))
    order = np.lexsort((record_at, chunk_at, ns))  # rosbags: log time, then chunk, then place in the chunk
    buffer = np.frombuffer(b"".join(datas), dtype=np.uint8)
    conn = conn.astype(np.int64)
    return RawMessages(conn[order], ns[order], Payloads(buffer, start[order], size[order]))

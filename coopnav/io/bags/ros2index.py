"""A ROS2 bag's per-topic message counts and first and last times from its storage's index, no message read.

``coopnav inspect`` lists each topic's count and time span. A ROS1 bag's index
gives them (:mod:`coopnav.io.bags.ros1index`); a ROS2 bag's storage has its own:

* MCAP: after each chunk, one message index record per channel holds every
  message's ``log_time`` (the bag time rosbags yields) and its offset in the
  chunk. Each is ``op=0x07``, a ``uint64`` record length, the ``uint16`` channel
  id, a ``uint32`` byte length and ``(uint64 log_time, uint64 offset)`` pairs, so a
  chunk's records are read in one ``read`` and each channel's times are one
  ``np.frombuffer``, whatever the number of messages. (The summary's statistics
  record has per-channel counts but only the whole bag's span.)
* SQLite: one ``COUNT``/``MIN``/``MAX`` query grouped by topic over the
  ``messages`` table.

Anything else (an MCAP without chunk indexes, a record that is not a message
index, a storage this does not know) gives ``None``, and the survey reads every
message's time instead.
"""

from __future__ import annotations

import struct
from typing import BinaryIO

import numpy as np
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_mcap import ChunkInfo, McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

#: ``(n, first, last)`` per topic: the survey's counts and spans (bag time, ns).
Spans = dict[str, tuple[int, int, int]]

_OP_MESSAGE_INDEX = 0x07
_HEAD = struct.Struct("<BQHI")  # op, record length, channel id, byte length of the pairs
_PAIR = np.dtype([("log_time", "<u8"), ("offset", "<u8")])


def _merge(spans: Spans, topic: str, n: int, first: int, last: int) -> None:
    if not n:
        return
    had, low, high = spans.get(topic, (0, first, last))
    spans[topic] = (had + n, min(low, first), max(high, last))


def mcap_chunk_index(bio: BinaryIO, chunk: ChunkInfo) -> dict[int, np.ndarray] | None:
    """One MCAP chunk's message index: by channel id, each message's ``(log_time, offset)`` in the chunk.

    Args:
        bio: The open file.
        chunk: The chunk's index entry (rosbags' ``ChunkInfo``).

    Returns:
        Channel id to its entries (``log_time``, ``offset`` fields), or ``None`` if the index
        records are not as MCAP writes them.
    """
    if not chunk.message_index_offsets:
        return {}
    start = min(chunk.message_index_offsets.values())
    end = chunk.chunk_start_offset + chunk.chunk_length + chunk.message_index_length
    bio.seek(start)
    data = bio.read(end - start)
    if len(data) != end - start:
        return None
    out: dict[int, np.ndarray] = {}
    pos = 0
    while pos + _HEAD.size <= len(data):
        op, length, channel, size = _HEAD.unpack_from(data, pos)
        body = pos + _HEAD.size
        if op != _OP_MESSAGE_INDEX or length != 2 + 4 + size or size % _PAIR.itemsize or body + size > len(data):
            return None
        out[channel] = np.frombuffer(data, dtype=_PAIR, count=size // _PAIR.itemsize, offset=body)
        pos = body + size
    return out if pos == len(data) else None


def mcap_spans(storage: McapReader) -> Spans | None:
    """Each topic's count and span from an open MCAP storage's message indexes (rosbags' ``McapReader``).

    Args:
        storage: The storage reader (its chunk infos, channels and open file).

    Returns:
        The spans, or ``None`` if the file has no chunk index or one that is not as MCAP writes it.
    """
    chunks, channels, bio = storage.chunks, storage.channels, storage.bio
    if not chunks or bio is None:
        return None
    spans: Spans = {}
    for chunk in chunks:
        index = mcap_chunk_index(bio, chunk)
        if index is None:
            return None
        for channel, entries in index.items():
            if channel not in channels:
                return None
            t = entries["log_time"]
            if len(t):
                _merge(spans, channels[channel].topic, len(t), int(t.min()), int(t.max()))
    return spans


def sqlite_spans(storage: Sqlite3Reader) -> Spans:
    """Each topic's count and span from an open SQLite storage, one query.

    Messages join their topic as rosbags' reader joins them (a message of no listed topic is
    one rosbags never yields, so it is not counted here either).

    Args:
        storage: The storage reader (its open database connection).

    Returns:
        The spans.
    """
    assert storage.dbconn is not None
    rows = storage.dbconn.execute(
        "SELECT topics.name, COUNT(*), MIN(messages.timestamp), MAX(messages.timestamp) "
        "FROM messages JOIN topics ON messages.topic_id = topics.id GROUP BY topics.id"
    )
    spans: Spans = {}
    for topic, n, first, last in rows:
        _merge(spans, str(topic), int(n), int(first), int(last))
    return spans


def storages(bag: object) -> list[object]:
    """The open storage readers of one of rosbags' ROS2 readers (a bag directory has one per file).

    Args:
        bag: One of ``AnyReader.readers``.

    Returns:
        Its storages (none for a reader of another kind).
    """
    storage = getattr(bag, "storage", None)
    if isinstance(storage, DirectoryReader):
        return list(storage.storages)
    return [] if storage is None else [storage]


def ros2_spans(bag: object) -> Spans | None:
    """Each topic's count and span over a ROS2 bag's storage files, from their indexes.

    Args:
        bag: An open rosbags ROS2 reader (one of ``AnyReader.readers``).

    Returns:
        The spans, or ``None`` if the bag has a storage with no index this reads.
    """
    found = storages(bag)
    if not found:
        return None
    spans: Spans = {}
    for storage in found:
        if isinstance(storage, Sqlite3Reader):
            got: Spans | None = sqlite_spans(storage)
        elif isinstance(storage, McapReader):
            got = mcap_spans(storage)
        else:
            got = None
        if got is None:
            return None
        for topic, (n, first, last) in got.items():
            _merge(spans, topic, n, first, last)
    return spans

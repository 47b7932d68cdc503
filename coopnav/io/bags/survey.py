"""What is in a bag: topics, types, counts, time spans, modem ids and frames (for ``coopnav inspect``)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Collection, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection

from coopnav.io.bags import msgdefs
from coopnav.io.bags.bagfile import decode, iter_messages, iter_raw, open_bag
from coopnav.io.bags.layout import fixed_columns
from coopnav.io.bags.mcapraw import mcap_raw
from coopnav.io.bags.reader import raw_messages, read_embedded
from coopnav.io.bags.ros1index import index_tables
from coopnav.io.bags.ros1raw import ros1_raw
from coopnav.io.bags.ros2index import ros2_spans
from coopnav.io.bags.topicmap import TopicMap

_ENDS = ("src", "dest")  # an AcousticRange's two modem ids


@dataclass(frozen=True, slots=True)
class TopicSummary:
    """One topic of a bag.

    Attributes:
        topic: The topic.
        msgtype: Its message type.
        count: Messages on it.
        first_ns: Bag time of the first (ns), ``None`` if there are none.
        last_ns: Bag time of the last (ns).
    """

    topic: str
    msgtype: str
    count: int
    first_ns: int | None
    last_ns: int | None


@dataclass(frozen=True, slots=True)
class BagSurvey:
    """A bag's table of contents.

    Attributes:
        path: The bag.
        ros1: ROS1 (``True``) or ROS2.
        topics: Every topic, by name.
        embedded_map: The topic map a coopnav bag carries, if any.
        modem_ids: Range topic to the modem ids seen in its ``src`` and ``dest`` (empty when not
            asked for: :func:`survey_of`).
        frame_ids: Odometry topic to the ``header.frame_id`` of its first message.
    """

    path: Path
    ros1: bool
    topics: tuple[TopicSummary, ...]
    embedded_map: TopicMap | None
    modem_ids: Mapping[str, tuple[int, ...]]
    frame_ids: Mapping[str, str]

    @property
    def types(self) -> dict[str, str]:
        """Topic to message type."""
        return {s.topic: s.msgtype for s in self.topics}

    @property
    def span_ns(self) -> tuple[int, int] | None:
        """First and last bag time over all topics, ``None`` for an empty bag."""
        firsts = [s.first_ns for s in self.topics if s.first_ns is not None]
        lasts = [s.last_ns for s in self.topics if s.last_ns is not None]
        return (min(firsts), max(lasts)) if firsts else None


def survey_bag(path: str | Path) -> BagSurvey:
    """Read a bag's table of contents (every message's time; ranges and one Odometry per topic decoded).

    A ROS1 bag's counts and spans come from its index, read with the bag; a ROS2 bag's
    messages are read for them.

    Args:
        path: The bag (as :func:`coopnav.io.bags.read_bag` takes it).

    Returns:
        The survey.

    Raises:
        BagError: If the bag is missing or damaged.
    """
    p = Path(path)
    with open_bag(p) as reader:
        return survey_of(reader, p)


def survey_of(reader: AnyReader, p: Path, *, modem_ids: bool | None = True) -> BagSurvey:
    """:func:`survey_bag` of a bag already open (to read it once for several purposes).

    The modem ids are what a guessed topic map needs, and the one part of a ROS1 or MCAP
    survey that reads messages on every chunk (a bag's ranges lie all through it).

    Args:
        reader: The open reader (:func:`~coopnav.io.bags.bagfile.open_bag`).
        p: The bag, for messages.
        modem_ids: Read the range topics' modem ids (``None``: only if the bag carries no
            topic map, the one case a map is guessed without being asked for).

    Returns:
        The survey.

    Raises:
        BagError: If the bag is damaged.
    """
    by_topic: dict[str, list[Connection]] = defaultdict(list)
    for conn in reader.connections:
        by_topic[conn.topic].append(conn)
    embedded, _ = read_embedded(reader, p, by_topic)
    spans = _indexed_spans(reader)
    if spans is None:  # no index to read: every message's time, and the ranges decoded, in one pass
        times: dict[str, list[int]] = defaultdict(list)
        ids = _modem_ids(_timed_ranges(reader, p, times))
        spans = {t: (len(ts), min(ts), max(ts)) for t, ts in times.items()}
    elif modem_ids or (modem_ids is None and embedded is None):
        ids = _range_ids(reader, p, [c for c in reader.connections if c.msgtype == msgdefs.ACOUSTIC_RANGE])
    else:
        ids = {}
    frames: dict[str, str] = {}
    for conn, msg in _first_messages(reader, p, [c for c in reader.connections if c.msgtype == msgdefs.ODOMETRY]):
        frames.setdefault(conn.topic, str(msg.header.frame_id))
    summaries = tuple(
        TopicSummary(name, info.msgtype or "?", *spans.get(name, (0, None, None)))
        for name, info in sorted(reader.topics.items())
    )
    return BagSurvey(p, not reader.is2, summaries, embedded, ids, frames)


def _first_messages(reader: AnyReader, p: Path, conns: list[Connection]) -> Iterator[tuple[Connection, Any]]:
    """Each connection's first message (by time), decoded: cut from a ROS1 or MCAP bag's chunk, else through rosbags."""
    for conn in conns:
        direct = mcap_raw(reader, [conn], first_only=True) if reader.is2 else ros1_raw(reader, [conn], first_only=True)
        if direct is not None:
            yield from ((conn, decode(reader, p, conn, raw)) for raw in direct.raws)
            continue
        for _, _, msg in iter_messages(reader, p, [conn]):
            yield conn, msg
            break


def _entries(bag: object) -> dict[int, np.ndarray] | None:
    """Each connection's index as a ``(n, 3)`` table whose column 0 is the time (ns), if the reader has one."""
    tables = index_tables(bag)
    if tables is not None:
        return tables
    indexes = getattr(bag, "indexes", None)
    if not isinstance(indexes, dict):
        return None
    return {c: np.array([e.time for e in v], dtype=np.int64).reshape(-1, 1) for c, v in indexes.items()}


def _indexed_spans(reader: AnyReader) -> dict[str, tuple[int, int, int]] | None:
    """Each topic's message count and first and last bag time from the bag's index, without reading a message.

    rosbags reads a ROS1 bag's messages by this index (each connection's, sorted by time), so it
    counts exactly the messages a read yields; a ROS2 bag's come from its storage's index
    (:mod:`coopnav.io.bags.ros2index`). ``None`` if there is none to read (every message's time is read instead).
    """
    spans: dict[str, tuple[int, int, int]] = {}
    if reader.is2:  # each storage's own index (MCAP's message indexes, SQLite's aggregates)
        for bag in reader.readers:
            got = ros2_spans(bag)
            if got is None:
                return None
            for topic, (n, first, last) in got.items():
                had, low, high = spans.get(topic, (0, first, last))
                spans[topic] = (had + n, min(low, first), max(high, last))
        return spans
    for bag in reader.readers:
        tables = _entries(bag)
        if tables is None:
            return None
        for conn in bag.connections:
            entries = tables.get(conn.id)
            if entries is None or not len(entries):
                continue
            head, tail = int(entries[0, 0]), int(entries[-1, 0])
            n, first, last = spans.get(conn.topic, (0, head, tail))
            spans[conn.topic] = (n + len(entries), min(first, head), max(last, tail))
    return spans


def _timed_ranges(reader: AnyReader, path: Path, times: dict[str, list[int]]) -> Iterator[tuple[Connection, Any]]:
    """Every message's time into ``times``, and the range messages decoded, in one pass over the bag."""
    for conn, ns, raw in iter_raw(reader, path):
        times[conn.topic].append(ns)
        if conn.msgtype == msgdefs.ACOUSTIC_RANGE:
            yield conn, decode(reader, path, conn, raw)


def _range_ids(reader: AnyReader, p: Path, ranges: list[Connection]) -> dict[str, tuple[int, ...]]:
    """The modem ids of some range connections: each connection's ``src`` and ``dest`` read as columns.

    A connection whose messages have no fixed layout (:func:`~coopnav.io.bags.layout.fixed_columns`)
    is decoded message by message, which gives the same ids.
    """
    ids: dict[str, set[int]] = defaultdict(set)
    slow: list[Connection] = []
    for conn in ranges:
        got = raw_messages(reader, p, [conn])
        if not len(got.raws):
            continue
        first = decode(reader, p, conn, got.raws[0])
        cols = fixed_columns(reader.typestore, conn.msgtype, got.raws, not reader.is2, _ENDS, first)
        if cols is None:
            slow.append(conn)
            continue
        # A set, not np.unique: its first call imports numpy.ma (60 ms) to find a few ids.
        ids[conn.topic] |= {*cols["src"].tolist(), *cols["dest"].tolist()}
    for topic, seen in _modem_ids((conn, msg) for conn, _, msg in iter_messages(reader, p, slow)).items():
        ids[topic] |= set(seen)
    return {t: tuple(sorted(v)) for t, v in sorted(ids.items())}


def _modem_ids(ranges: Iterable[tuple[Connection, Any]]) -> dict[str, tuple[int, ...]]:
    ids: dict[str, set[int]] = defaultdict(set)
    for conn, msg in ranges:
        ids[conn.topic] |= {int(msg.src), int(msg.dest)}
    return {t: tuple(sorted(v)) for t, v in sorted(ids.items())}


def read_modem_ids(path: str | Path, topics: Collection[str]) -> dict[str, tuple[int, ...]]:
    """The modem ids a bag's range topics hold, whatever a topic map names them (decodes those topics only).

    Args:
        path: The bag (as :func:`coopnav.io.bags.read_bag` takes it).
        topics: The range topics to read.

    Returns:
        Topic to the ids seen in its ``src`` and ``dest`` (topics without messages left out).

    Raises:
        BagError: If the bag is missing or damaged.
    """
    p = Path(path)
    with open_bag(p) as reader:
        ranges = [c for c in reader.connections if c.msgtype == msgdefs.ACOUSTIC_RANGE and c.topic in topics]
        return _range_ids(reader, p, ranges)

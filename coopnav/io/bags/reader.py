"""Read a ROS bag (ROS1 ``.bag``, ROS2 sqlite3 or MCAP) into coopnav records.

Each mapped topic's messages become records (see :mod:`coopnav.io.bags.topicmap`
for the map, :mod:`coopnav.io.bags.odometry` for frames), and the truth files the
map names (:mod:`coopnav.io.bags.truthfiles`: TUM, ENU) join them after the bag's
messages, screened alike. A record's time is
its ``header.stamp`` (the bag time if the stamp is zero). The records are
sorted by time; ties keep bag order, except in ROS1 bags coopnav wrote, where
``Header.seq`` restores the writer's order. Nothing is dropped silently: out of
order stamps, rejected messages (by the checks every reader shares,
:mod:`coopnav.io.screen`), copies of one stamp (:mod:`coopnav.io.duplicates`)
and ignored topics are counted in the :class:`~coopnav.io.log.ReadReport` and
logged as warnings.

The messages are read per topic (a ROS1 bag's straight from its chunks,
:mod:`coopnav.io.bags.ros1raw`) and a clean ``Odometry`` or ``AcousticRange``
topic is decoded and screened as arrays (:mod:`coopnav.io.bags.columns`); any
other topic, or one with a message to reject, is decoded message by message
(:mod:`coopnav.io.bags.each`). Either way the records and the report are the
same (:mod:`coopnav.io.bags.assemble`). :func:`read_bag_rows` stops before
making the records, for a caller that only counts them.

A bag rosbags cannot open or decode, or one that yields fewer messages on a
mapped topic than its index lists (an MCAP chunk that no longer parses), is a
:class:`~coopnav.io.bags.bagfile.BagError`; a bit flip inside one message's
payload goes unnoticed, as rosbags checks no CRCs.
"""

from __future__ import annotations

import dataclasses
import logging
from collections import Counter, defaultdict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection

from coopnav.errors import ConfigError
from coopnav.io.bags import msgdefs
from coopnav.io.bags.assemble import BagRows, Found, assemble
from coopnav.io.bags.bagfile import BagError, decode, iter_messages, iter_raw, open_bag
from coopnav.io.bags.columns import Source, odometry_rows, range_rows
from coopnav.io.bags.each import lacks_field, one_by_one, truth_file
from coopnav.io.bags.mcapraw import mcap_raw
from coopnav.io.bags.navtypes import NED_TYPES, integrates
from coopnav.io.bags.payloads import Payloads
from coopnav.io.bags.ros1raw import RawMessages, ros1_raw
from coopnav.io.bags.topicmap import Role, TopicMap, topic_map_from_mapping
from coopnav.io.bags.writer import METADATA_TOPIC, TOPIC_MAP_TOPIC
from coopnav.io.log import MissionLog
from coopnav.io.parsing import parse_json, parse_toml

logger = logging.getLogger(__name__)
OWN_TOPICS = (METADATA_TOPIC, TOPIC_MAP_TOPIC)
_MIXED_FIX = "map one DR (and truth) topic per vehicle, and record each source on a topic of its own"


def _last_string(reader: AnyReader, path: Path, conns: list[Connection]) -> str | None:
    text: str | None = None
    for _, _, msg in iter_messages(reader, path, conns):
        text = str(msg.data)
    return text


def read_embedded(
    reader: AnyReader, path: Path, by_topic: dict[str, list[Connection]]
) -> tuple[TopicMap | None, dict[str, Any]]:
    """The topic map and metadata a coopnav bag carries.

    Args:
        reader: An open reader.
        path: The bag, for messages.
        by_topic: The reader's connections by topic.

    Returns:
        ``(map or None, metadata or {})``.

    Raises:
        BagError: If either is present but invalid.
    """
    metadata: dict[str, Any] = {}
    meta_text = _last_string(reader, path, by_topic.get(METADATA_TOPIC, []))
    if meta_text is not None:
        loaded = parse_json(meta_text, f"{path}: {METADATA_TOPIC}", BagError, source="bag")
        if not isinstance(loaded, dict):
            raise BagError(f"{path}: {METADATA_TOPIC} must hold a JSON object, not {type(loaded).__name__}")
        metadata = loaded
    map_text = _last_string(reader, path, by_topic.get(TOPIC_MAP_TOPIC, []))
    if map_text is None:
        return None, metadata
    try:
        table = parse_toml(map_text, "the embedded map")
        return topic_map_from_mapping(table, f"{path}: embedded topic map"), metadata
    except ConfigError as exc:
        raise BagError(f"{path}: {TOPIC_MAP_TOPIC} is not a valid topic map ({exc}); pass one instead") from None


def check_topics(path: Path, tmap: TopicMap, roles: dict[str, Role], topics: dict[str, str]) -> None:
    """Refuse a map whose topic is missing from the bag or of a type its role does not read.

    Args:
        path: The bag, for messages.
        tmap: The map.
        roles: Its roles (:meth:`TopicMap.roles`).
        topics: The bag's topics and their types.

    Raises:
        BagError: Naming the topic, its type and what the role needs.
    """
    listed = ", ".join(f"{t} ({ty})" for t, ty in sorted(topics.items())) or "no topics"
    for topic, role in roles.items():
        if topic not in topics:
            raise BagError(f"{path}: no topic {topic!r} (the map's {role.key}); the bag has: {listed}")
        if topics[topic] not in role.msgtypes:
            needs = role.msgtype if len(role.msgtypes) == 1 else f"one of {', '.join(role.msgtypes)}"
            raise BagError(f"{path}: {topic} is {topics[topic]}, but the map's {role.key} needs {needs}")
        if role.vehicle is None or topics[topic] not in NED_TYPES:
            continue
        vehicle = tmap.vehicle(role.vehicle)
        if vehicle.frame == "enu":
            raise BagError(
                f"{path}: vehicles.{role.vehicle}.frame is 'enu', but {topic} is {topics[topic]}, which is NED "
                "by definition; set frame = 'auto' (or map the ENU topic to a vehicle of its own)"
            )
        if role.kind == "dr" and vehicle.dr_from == "twist":
            raise BagError(
                f"{path}: vehicles.{role.vehicle}.dr_from is 'twist', but {topic} is {topics[topic]}, which "
                "carries its own position; remove dr_from (it integrates an Odometry's twist)"
            )


def _columnar(reader: AnyReader, p: Path, tmap: TopicMap, role: Role, got: _Gathered) -> Found | None:
    """A topic decoded as columns (:mod:`coopnav.io.bags.columns`), or ``None`` if it cannot be."""
    source = got.source
    if (got.conn != got.conn[0]).any():
        return None  # two connections on one topic: bag order across them is the one-by-one path's
    conn = got.wanted[int(got.conn[0])]
    try:
        first = decode(reader, p, conn, source.raws[0])
        if role.kind == "ranges":
            decoded = range_rows(reader.typestore, source, not reader.is2, tmap.range_topic(source.topic), first)
        elif role.kind in ("dr", "truth") and conn.msgtype == msgdefs.ODOMETRY:
            assert role.vehicle is not None
            vehicle = tmap.vehicle(role.vehicle)
            truth = role.kind == "truth"
            if integrates(conn.msgtype, truth, vehicle.dr_from):
                return None
            decoded = odometry_rows(reader.typestore, source, not reader.is2, role.vehicle, vehicle.frame, truth, first)
        else:
            return None
    except AttributeError as exc:
        raise lacks_field(p, conn, exc) from None
    if decoded is None:
        return None
    frame = None if decoded.frame is None else (frozenset({decoded.frame}), int(source.index[0]))
    return Found(decoded.rows, (), frame, (decoded.unstamped, decoded.first_unstamped))


@dataclass(frozen=True, slots=True)
class _Gathered:
    """One topic's raw messages and the connection of each (its place in ``wanted``)."""

    source: Source
    conn: np.ndarray
    wanted: list[Connection]

    @property
    def conns(self) -> list[Connection]:
        """Each message's connection."""
        return [self.wanted[c] for c in self.conn.tolist()]


def raw_messages(reader: AnyReader, p: Path, wanted: list[Connection]) -> RawMessages:
    """Every wanted message, in bag order: from a ROS1 or MCAP bag's chunks directly, else through rosbags.

    Args:
        reader: The open reader.
        p: The bag, for messages.
        wanted: The connections to read.

    Returns:
        The messages (each with its connection as its place in ``wanted``).

    Raises:
        BagError: If the bag's data cannot be read.
    """
    if not wanted:
        return RawMessages(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), Payloads.of([]))
    direct = ros1_raw(reader, wanted) if not reader.is2 else mcap_raw(reader, wanted)
    if direct is not None:
        return direct
    position = {c.id: k for k, c in enumerate(wanted)}
    conn: list[int] = []
    stamps: list[int] = []
    raws: list[bytes] = []
    for c, ns, raw in iter_raw(reader, p, wanted):
        conn.append(position[c.id])
        stamps.append(ns)
        raws.append(raw)
    return RawMessages(np.array(conn, dtype=np.int64), np.array(stamps, dtype=np.int64), Payloads.of(raws))


def _gather(reader: AnyReader, p: Path, wanted: list[Connection]) -> tuple[list[_Gathered], Counter[int]]:
    """Every wanted message's raw bytes, by topic, each with its position in bag order."""
    got = raw_messages(reader, p, wanted)
    read: Counter[int] = Counter(
        dict(zip([c.id for c in wanted], np.bincount(got.conn, minlength=len(wanted)).tolist(), strict=True))
    )
    topics = list(dict.fromkeys(c.topic for c in wanted))
    topic_of = np.array([topics.index(c.topic) for c in wanted], dtype=np.int64)
    of_message = topic_of[got.conn] if len(got.conn) else got.conn
    out = []
    for k, topic in enumerate(topics):
        index = np.flatnonzero(of_message == k)
        if not len(index):
            continue
        conn = got.conn[index]
        source = Source(topic, wanted[int(conn[0])].msgtype, index, got.ns[index], got.raws.take(index))
        out.append(_Gathered(source, conn, wanted))
    return out, read


def read_bag_rows(path: str | Path, topic_map: TopicMap | None = None) -> BagRows:
    """Read a bag's mapped topics into rows: the report now, the records when asked for.

    Args:
        path: As for :func:`read_bag`.
        topic_map: As for :func:`read_bag`.

    Returns:
        The rows (:meth:`BagRows.log` is what :func:`read_bag` returns).

    Raises:
        BagError: As for :func:`read_bag`.
        LogFormatError: As for :func:`read_bag`.
    """
    p = Path(path)
    with open_bag(p) as reader:
        return rows_from(reader, p, topic_map)


def rows_from(reader: AnyReader, p: Path, topic_map: TopicMap | None = None) -> BagRows:
    """:func:`read_bag_rows` on a bag already open (to read it once for several purposes).

    Args:
        reader: The open reader (:func:`~coopnav.io.bags.bagfile.open_bag`).
        p: The bag, for messages.
        topic_map: As for :func:`read_bag`.

    Returns:
        The rows.

    Raises:
        BagError: As for :func:`read_bag`.
        LogFormatError: As for :func:`read_bag`.
    """
    topics = {name: info.msgtype or "?" for name, info in reader.topics.items()}
    by_topic: dict[str, list[Connection]] = defaultdict(list)
    for conn in reader.connections:
        by_topic[conn.topic].append(conn)
    embedded, metadata = read_embedded(reader, p, by_topic)
    tmap = topic_map or embedded
    if tmap is None:
        raise BagError(
            f"{p}: the bag holds no coopnav topic map; pass one (--topics MAP.toml), 'coopnav inspect {p}' suggests one"
        )
    roles = tmap.roles()
    check_topics(p, tmap, roles, topics)
    wanted = [c for c in reader.connections if c.topic in roles]
    # Header.seq is the write order only in ROS1 bags coopnav wrote (it carries its map).
    use_seq = embedded is not None and not reader.is2
    gathered, read = _gather(reader, p, wanted)
    found = []
    for got in gathered:
        role = roles[got.source.topic]
        fast = _columnar(reader, p, tmap, role, got)
        found.append(fast or one_by_one(reader, p, tmap, role, got.source, got.conns, use_seq))
    _check_counts(p, wanted, read)
    start = sum(read.values())
    for truth in tmap.truth_files:
        found.append(truth_file(truth, start))
        start += len(found[-1].rows.t) + len(found[-1].rejected)
    unknown = {t: ty for t, ty in sorted(topics.items()) if t not in roles and t not in OWN_TOPICS}
    report, order = assemble(found, use_seq, _MIXED_FIX, p)
    report = dataclasses.replace(report, unknown_topics=unknown)
    for line in report.lines():
        (logger.info if line.startswith("ignored") else logger.warning)("%s: %s", p, line)
    return BagRows(p, metadata, tmap, report, [f.rows for f in found], order)


def read_bag(path: str | Path, topic_map: TopicMap | None = None) -> MissionLog:
    """Read a bag's mapped topics into time-ordered coopnav records.

    Args:
        path: A ``.bag`` file, a ROS2 bag directory, its storage file, or the
            ``.db3`` / ``.mcap`` name coopnav wrote it under.
        topic_map: Which topics hold what; default: the map a coopnav bag embeds
            (a map given here wins over it).

    Returns:
        The log, with its repair and rejection report.

    Raises:
        BagError: If the bag is missing, damaged or truncated, has no topic map,
            or lacks (or mistypes) a mapped topic.
        LogFormatError: If two sources are mixed in one vehicle's DR or truth
            (:func:`coopnav.io.duplicates.screen_duplicates`).
    """
    return read_bag_rows(path, topic_map).log()


def _check_counts(path: Path, conns: Iterable[Connection], read: Counter[int]) -> None:
    # MCAP chunks that fail to decode are skipped by the reader without an error; the index still counts them.
    for conn in conns:
        if read[conn.id] < conn.msgcount:
            raise BagError(
                f"{path}: read {read[conn.id]} of the {conn.msgcount} messages the index lists on {conn.topic}; "
                "the bag is corrupt or truncated: copy or record it again"
            )

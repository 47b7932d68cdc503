"""Read a ROS bag (ROS1 ``.bag``, ROS2 sqlite3 or MCAP) into coopnav records.

Each mapped topic's messages become records (see :mod:`coopnav.io.bags.topicmap`
for the map, :mod:`coopnav.io.bags.odometry` for frames), and the truth files the
map names (:mod:`coopnav.io.bags.truthfiles`: TUM, ENU) join them, screened alike. A record's time is
its ``header.stamp`` (the bag time if the stamp is zero). The records are
sorted by time; ties keep bag order, except in ROS1 bags coopnav wrote, where
``Header.seq`` restores the writer's order. Nothing is dropped silently: out of
order stamps, rejected messages (by the checks every reader shares,
:mod:`coopnav.io.screen`), copies of one stamp (:mod:`coopnav.io.duplicates`)
and ignored topics are counted in the :class:`~coopnav.io.log.ReadReport` and
logged as warnings.

A bag rosbags cannot open or decode, or one that yields fewer messages on a
mapped topic than its index lists (an MCAP chunk that no longer parses), is a
:class:`~coopnav.io.bags.bagfile.BagError`; a bit flip inside one message's
payload goes unnoticed, as rosbags checks no CRCs.
"""

from __future__ import annotations

import logging
from collections import Counter, defaultdict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection

from coopnav.errors import ConfigError, MessageError
from coopnav.io.bags.bagfile import BagError, iter_messages, open_bag
from coopnav.io.bags.navtypes import NED_TYPES, integrates, nav_record
from coopnav.io.bags.odometry import Frame, detect_frame
from coopnav.io.bags.records import custom_record, range_from
from coopnav.io.bags.stamps import from_ns, time_ns
from coopnav.io.bags.topicmap import Role, TopicMap, topic_map_from_mapping
from coopnav.io.bags.twist import TwistIntegrator
from coopnav.io.bags.writer import METADATA_TOPIC, TOPIC_MAP_TOPIC
from coopnav.io.duplicates import screen_duplicates
from coopnav.io.formats.tum import read_tum
from coopnav.io.log import MissionLog, ReadReport
from coopnav.io.parsing import parse_json, parse_toml
from coopnav.io.report import Rejections
from coopnav.io.screen import Rejection, record_time, stamp_rejection
from coopnav.messages import Message

logger = logging.getLogger(__name__)
OWN_TOPICS = (METADATA_TOPIC, TOPIC_MAP_TOPIC)
_MIXED_FIX = "map one DR (and truth) topic per vehicle, and record each source on a topic of its own"


@dataclass(slots=True)
class _Tally:
    """Counts gathered while decoding."""

    out_of_order: Counter[str]
    rejected: Rejections
    frames: defaultdict[str, set[Frame]]
    unstamped: Counter[str]
    last_t: dict[str, float]
    integrators: dict[str, TwistIntegrator]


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


def _check_topics(path: Path, tmap: TopicMap, roles: dict[str, Role], topics: dict[str, str]) -> None:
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


def _decode(tmap: TopicMap, role: Role, conn: Connection, ns: int, msg: Any, tally: _Tally) -> Message | None:
    topic = conn.topic
    stamp = time_ns(msg.header.stamp)
    if stamp == 0 and ns != 0:
        tally.unstamped[topic] += 1
        stamp = ns
    got = _record(tmap, role, conn, from_ns(stamp), msg, tally)
    if not isinstance(got, Rejection):
        got = stamp_rejection(got) or got
    if isinstance(got, Rejection):
        if tally.rejected.add(topic, got.reason, got.detail):
            logger.warning("%s: first rejected message (%s): %s", topic, got.reason, got.detail)
        return None
    return got


def _record(tmap: TopicMap, role: Role, conn: Connection, t: float, msg: Any, tally: _Tally) -> Message | Rejection:
    try:
        if role.kind in ("dr", "truth"):
            assert role.vehicle is not None
            vehicle = tmap.vehicle(role.vehicle)
            ned = conn.msgtype in NED_TYPES
            frame: Frame = "ned" if ned else detect_frame(msg.header.frame_id, vehicle.frame)
            tally.frames[conn.topic].add(frame)
            integrator = None
            if integrates(conn.msgtype, role.kind == "truth", vehicle.dr_from):
                integrator = tally.integrators.get(conn.topic)
                if integrator is None:  # one per topic, made at its first message
                    integrator = tally.integrators[conn.topic] = TwistIntegrator(conn.topic, role.vehicle)
            return nav_record(conn.msgtype, msg, t, role.vehicle, frame, role.kind == "truth", integrator)
        if role.kind == "ranges":
            return range_from(msg, t, tmap.range_topic(conn.topic))
        return custom_record(conn.msgtype, msg, t)
    except MessageError as exc:
        return Rejection("invalid", str(exc))


def _order_key(record: Message, index: int, seq: int | None) -> tuple[float, int]:
    return record_time(record), index if seq is None else seq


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
    p = Path(path)
    with open_bag(p) as reader:
        topics = {name: info.msgtype or "?" for name, info in reader.topics.items()}
        by_topic: dict[str, list[Connection]] = defaultdict(list)
        for conn in reader.connections:
            by_topic[conn.topic].append(conn)
        embedded, metadata = read_embedded(reader, p, by_topic)
        tmap = topic_map or embedded
        if tmap is None:
            raise BagError(
                f"{p}: the bag holds no coopnav topic map; pass one (--topics MAP.toml), "
                f"'coopnav inspect {p}' suggests one"
            )
        roles = tmap.roles()
        _check_topics(p, tmap, roles, topics)
        wanted = [c for c in reader.connections if c.topic in roles]
        # Header.seq is the write order only in ROS1 bags coopnav wrote (it carries its map).
        use_seq = embedded is not None and not reader.is2
        tally = _Tally(Counter(), Rejections(), defaultdict(set), Counter(), {}, {})
        keyed: list[tuple[tuple[float, int], Message]] = []
        sources: list[str] = []
        read: Counter[int] = Counter()
        for index, (conn, ns, msg) in enumerate(iter_messages(reader, p, wanted)):
            read[conn.id] += 1
            try:
                record = _decode(tmap, roles[conn.topic], conn, ns, msg, tally)
            except AttributeError as exc:
                raise BagError(
                    f"{p}: a {conn.msgtype} message on {conn.topic} lacks a field coopnav reads ({exc}); "
                    "the bag's definition of the type differs from coopnav's"
                ) from None
            if record is None:
                continue
            t = record_time(record)
            if t < tally.last_t.get(conn.topic, t):
                tally.out_of_order[conn.topic] += 1
            tally.last_t[conn.topic] = max(t, tally.last_t.get(conn.topic, t))
            keyed.append((_order_key(record, index, int(msg.header.seq) if use_seq else None), record))
            sources.append(conn.topic)
        _check_counts(p, wanted, read)
        unknown = {t: ty for t, ty in sorted(topics.items()) if t not in roles and t not in OWN_TOPICS}
    _add_truth_files(tmap, tally, keyed, sources)
    keep = screen_duplicates([r for _, r in keyed], sources, tally.rejected, p, _MIXED_FIX)
    keyed = [item for item, k in zip(keyed, keep, strict=True) if k]
    report = ReadReport(
        out_of_order=dict(tally.out_of_order),
        rejected=tally.rejected.rejected(),
        unknown_topics=unknown,
        frames={t: "+".join(sorted(f)) for t, f in tally.frames.items()},
        unstamped=dict(tally.unstamped),
    )
    for line in report.lines():
        (logger.info if line.startswith("ignored") else logger.warning)("%s: %s", p, line)
    keyed.sort(key=lambda item: item[0])
    return MissionLog(p, metadata, tuple(r for _, r in keyed), tmap, report, tmap.beacons)


def _add_truth_files(
    tmap: TopicMap, tally: _Tally, keyed: list[tuple[tuple[float, int], Message]], sources: list[str]
) -> None:
    """Append the map's TUM truth (ENU, read through the input door), screened as a topic's messages are.

    Raises:
        LogFormatError: If a file cannot be read or has a bad line (naming ``file:line``).
    """
    after = max((key[1] for key, _ in keyed), default=-1) + 1  # ties with the bag's records go after them
    for truth in tmap.truth_files:
        source = str(truth.path)
        tally.frames[source].add("enu")  # TUM is ENU by definition
        for record in read_tum(truth.path, truth.vehicle):
            rejection = stamp_rejection(record)
            if rejection is not None:
                if tally.rejected.add(source, rejection.reason, rejection.detail):
                    logger.warning("%s: first rejected pose (%s): %s", source, rejection.reason, rejection.detail)
                continue
            keyed.append((_order_key(record, after, None), record))
            after += 1
            sources.append(source)


def _check_counts(path: Path, conns: Iterable[Connection], read: Counter[int]) -> None:
    # MCAP chunks that fail to decode are skipped by the reader without an error; the index still counts them.
    for conn in conns:
        if read[conn.id] < conn.msgcount:
            raise BagError(
                f"{path}: read {read[conn.id]} of the {conn.msgcount} messages the index lists on {conn.topic}; "
                "the bag is corrupt or truncated: copy or record it again"
            )

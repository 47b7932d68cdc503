"""Decoding a topic message by message with rosbags: any type, any repair, every rejection explained.

The path the columns (:mod:`coopnav.io.bags.columns`) hand a topic to when its
messages are not all clean and fixed in layout: twists integrated, the foreign
DR types, coopnav's own records, and any topic with a message to reject.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection

from coopnav.errors import MessageError
from coopnav.io.bags.assemble import Found
from coopnav.io.bags.bagfile import BagError, decode
from coopnav.io.bags.columns import Source, TopicRows
from coopnav.io.bags.navtypes import NED_TYPES, integrates, nav_record
from coopnav.io.bags.odometry import Frame, detect_frame
from coopnav.io.bags.records import custom_record, range_from
from coopnav.io.bags.stamps import from_ns, time_ns
from coopnav.io.bags.topicmap import Role, TopicMap
from coopnav.io.bags.truthfiles import TruthFile
from coopnav.io.bags.twist import TwistIntegrator
from coopnav.io.duplicates import dup_key
from coopnav.io.formats.tum import read_tum
from coopnav.io.screen import Rejection, record_time, stamp_rejection
from coopnav.messages import Message


@dataclass(slots=True)
class _Tally:
    """What decoding one topic message by message gathers besides its records."""

    topic: str
    rejected: list[tuple[int, Rejection]] = field(default_factory=list)
    frames: set[Frame] = field(default_factory=set)
    unstamped: int = 0
    first_unstamped: int = -1
    integrator: TwistIntegrator | None = None


def _decode(tmap: TopicMap, role: Role, conn: Connection, ns: int, msg: Any, tally: _Tally) -> Message | Rejection:
    stamp = time_ns(msg.header.stamp)
    if stamp == 0 and ns != 0:
        tally.unstamped += 1
        stamp = ns
    got = _record(tmap, role, conn, from_ns(stamp), msg, tally)
    if not isinstance(got, Rejection):
        got = stamp_rejection(got) or got
    return got


def _record(tmap: TopicMap, role: Role, conn: Connection, t: float, msg: Any, tally: _Tally) -> Message | Rejection:
    try:
        if role.kind in ("dr", "truth"):
            assert role.vehicle is not None
            vehicle = tmap.vehicle(role.vehicle)
            ned = conn.msgtype in NED_TYPES
            frame: Frame = "ned" if ned else detect_frame(msg.header.frame_id, vehicle.frame)
            tally.frames.add(frame)
            integrator = None
            if integrates(conn.msgtype, role.kind == "truth", vehicle.dr_from):
                if tally.integrator is None:  # one per topic, made at its first message
                    tally.integrator = TwistIntegrator(conn.topic, role.vehicle)
                integrator = tally.integrator
            return nav_record(conn.msgtype, msg, t, role.vehicle, frame, role.kind == "truth", integrator)
        if role.kind == "ranges":
            return range_from(msg, t, tmap.range_topic(conn.topic))
        return custom_record(conn.msgtype, msg, t)
    except MessageError as exc:
        return Rejection("invalid", str(exc))


def lacks_field(path: Path, conn: Connection, exc: AttributeError) -> BagError:
    """The error for a message whose type, as the bag defines it, lacks a field coopnav reads."""
    return BagError(
        f"{path}: a {conn.msgtype} message on {conn.topic} lacks a field coopnav reads ({exc}); "
        "the bag's definition of the type differs from coopnav's"
    )


def one_by_one(
    reader: AnyReader, p: Path, tmap: TopicMap, role: Role, source: Source, conns: Sequence[Connection], use_seq: bool
) -> Found:
    """A topic decoded message by message with rosbags (any type, any repair, any rejection).

    Args:
        reader: The open reader.
        p: The bag, for messages.
        tmap: The topic map.
        role: The topic's role.
        source: Its messages.
        conns: The connection of each.
        use_seq: Keep each message's ``header.seq`` (ties in time are broken by it).

    Returns:
        What the topic holds.

    Raises:
        BagError: If a message cannot be decoded or lacks a field coopnav reads.
    """
    tally = _Tally(source.topic)
    records: list[Message] = []
    index: list[int] = []
    seq: list[int] = []
    for i, conn, ns, raw in zip(source.index.tolist(), conns, source.ns.tolist(), source.raws, strict=True):
        msg = decode(reader, p, conn, raw)
        before = tally.unstamped
        try:
            record = _decode(tmap, role, conn, ns, msg, tally)
        except AttributeError as exc:
            raise lacks_field(p, conn, exc) from None
        if tally.unstamped > before and tally.first_unstamped < 0:
            tally.first_unstamped = i
        if isinstance(record, Rejection):
            tally.rejected.append((i, record))
            continue
        records.append(record)
        index.append(i)
        seq.append(int(msg.header.seq) if use_seq else 0)
    frame = (frozenset(tally.frames), int(source.index[0])) if tally.frames else None
    rows = rows_of(tally.topic, records, index, seq)
    return Found(rows, tally.rejected, frame, (tally.unstamped, tally.first_unstamped))


def rows_of(topic: str, records: list[Message], index: Sequence[int], seq: Sequence[int]) -> TopicRows:
    """A topic's rows from its records already made (each with its bag-order position and tie-breaking seq)."""
    groups = [None if (k := dup_key(r)) is None else k[:3] for r in records]
    return TopicRows(
        topic, np.array(index, dtype=np.int64), np.array([record_time(r) for r in records], dtype=np.float64),
        np.array(seq, dtype=np.int64), groups, [type(r).__name__ for r in records], lambda: records,
    )  # fmt: skip


def truth_file(truth: TruthFile, start: int) -> Found:
    """A topic map's TUM truth file (ENU, read through the input door), screened as a topic's messages are.

    Its poses come after every message of the bag (positions from ``start`` on), so a tie
    in time with the bag's records puts them last.

    Args:
        truth: The map's entry.
        start: The bag-order position of its first pose (the bag's message count, or after
            the truth files before it).

    Returns:
        What the file holds, as a topic named by its path.

    Raises:
        LogFormatError: If the file cannot be read or has a bad line (naming ``file:line``).
    """
    records: list[Message] = []
    positions: list[int] = []
    rejected: list[tuple[int, Rejection]] = []
    for i, record in enumerate(read_tum(truth.path, truth.vehicle), start=start):
        rejection = stamp_rejection(record)
        if rejection is None:
            records.append(record)
            positions.append(i)
        else:
            rejected.append((i, rejection))
    # The seq that breaks ties in time is the position too: after the bag's records, as above.
    rows = rows_of(str(truth.path), records, positions, positions)
    return Found(rows, rejected, (frozenset({"enu"}), start), (0, -1))  # TUM is ENU by definition

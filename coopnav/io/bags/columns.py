"""One topic's messages as columns: decoded at once, screened at once, records made only when asked for.

:func:`odometry_rows` and :func:`range_rows` turn a whole ``Odometry`` DR or
truth topic, or an ``AcousticRange`` topic, into :class:`TopicRows` without a
Python object per message: the payloads are decoded by
:func:`~coopnav.io.bags.layout.fixed_columns`, and the conversions of
:mod:`coopnav.io.bags.odometry` and :mod:`coopnav.io.bags.records` and the
checks of :mod:`coopnav.io.screen` run on arrays, with the same arithmetic in
the same order (``math.atan2`` and ``math.hypot`` element by element, as
numpy's differ from them in the last bit), so every record is bit for bit what
the message-by-message path makes.

They are all or nothing: if any message of the topic would be rejected,
repaired in a way the columns do not model, or has no fixed layout, they
return ``None`` and the reader decodes that topic message by message, which
counts and explains each rejection. So a clean topic is fast and a hostile one
is exactly as before.
"""

from __future__ import annotations

import collections
import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

from coopnav.errors import MessageError
from coopnav.frames import wrap_angle
from coopnav.io.bags.layout import fixed_columns
from coopnav.io.bags.odometry import Frame, FrameChoice, detect_frame
from coopnav.io.bags.rangetopics import RangeTopic
from coopnav.io.bags.stamps import NS_PER_S, from_ns
from coopnav.io.screen import MAX_SECONDS, range_rejection
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

_STAMP = ("header.stamp.sec", "header.stamp.nanosec")
_POSE = tuple(f"pose.pose.position.{a}" for a in "xyz") + tuple(f"pose.pose.orientation.{a}" for a in "xyzw")
_SPEED = ("twist.twist.linear.x", "twist.twist.linear.y")
_RANGE = ("range_m", "src", "dest")
_SEQ = "header.seq"
#: Integer nanoseconds below this are exact as float64, so numpy's division rounds as Python's int / int does.
_EXACT_NS = 2**53
_MIN_NORM2 = 1e-12  # as coopnav.io.bags.odometry: a quaternion this close to zero has no orientation


@dataclass(frozen=True, slots=True)
class Source:
    """One topic's messages as read, in bag order.

    Attributes:
        topic: The topic.
        msgtype: Its type.
        index: Each message's position in the whole bag's order.
        ns: Each message's bag time (ns).
        raws: The serialised messages.
    """

    topic: str
    msgtype: str
    index: np.ndarray
    ns: np.ndarray
    raws: Sequence[bytes]


@dataclass(frozen=True, slots=True)
class TopicRows:
    """One topic's usable records, as columns, in bag order.

    Attributes:
        topic: The topic.
        index: Each record's position in the whole bag's order.
        t: Each record's time (:func:`~coopnav.io.screen.record_time`).
        seq: Each message's ``header.seq`` (ROS1), else zeros.
        groups: Each record's duplicate group (its type and vehicle, or its range's ends), or ``None``
            for records never screened as copies.
        kinds: The record type's name of each record (for counts without making them).
        make: Makes the records (all of them, in row order).
    """

    topic: str
    index: np.ndarray
    t: np.ndarray
    seq: np.ndarray
    groups: list[tuple[str, str, str] | None]
    kinds: list[str]
    make: Callable[[], list[Message]]


@dataclass(frozen=True, slots=True)
class Decoded:
    """What decoding one topic's columns found beyond its rows.

    Attributes:
        rows: The rows.
        frame: The convention its poses were read in (``None`` for ranges).
        unstamped: Messages given their bag time for a zero stamp.
        first_unstamped: The bag-order position of the first of them.
    """

    rows: TopicRows
    frame: Frame | None
    unstamped: int
    first_unstamped: int


def _times(source: Source, cols: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Record times (s), stamps (ns), and how many zero stamps took the bag time (and the first's position)."""
    stamp = cols[_STAMP[0]].astype(np.int64) * NS_PER_S + cols[_STAMP[1]].astype(np.int64)
    zero = (stamp == 0) & (source.ns != 0)
    stamp = np.where(zero, source.ns, stamp)
    exact = np.abs(stamp) < _EXACT_NS
    t = np.where(exact, stamp / NS_PER_S, 0.0)
    if not exact.all():  # epoch stamps (1.7e18 ns): Python's correctly rounded int / int
        far = np.flatnonzero(~exact)
        t[far] = [from_ns(n) for n in stamp[far].tolist()]
    first = int(source.index[np.argmax(zero)]) if zero.any() else -1
    return t, stamp, int(zero.sum()), first


def _stamps_ok(t: np.ndarray) -> bool:
    return bool(((t >= 0.0) & (t < MAX_SECONDS)).all())


def _columns(store: Typestore, source: Source, ros1: bool, wanted: tuple[str, ...], first: Any) -> Any:
    fields = wanted + _STAMP + ((_SEQ,) if ros1 else ())
    return fixed_columns(store, source.msgtype, source.raws, ros1, fields, first)


def _seq(cols: dict[str, np.ndarray], n: int) -> np.ndarray:
    return cols[_SEQ].astype(np.int64) if _SEQ in cols else np.zeros(n, dtype=np.int64)


def _headings(quaternion: Sequence[np.ndarray], frame: Frame, *, exact: bool) -> np.ndarray:
    """:func:`~coopnav.io.bags.odometry.quaternion_to_heading` of every row.

    ``exact``: with ``math.atan2`` row by row, bit for bit the record's; else with ``np.arctan2``,
    which may differ in the last bit but is finite exactly where it is (both are IEEE ``atan2``),
    which is all the screening asks.
    """
    qx, qy, qz, qw = quaternion
    ok = qx * qx + qy * qy + qz * qz + qw * qw > _MIN_NORM2
    num, den = 2.0 * (qw * qz + qx * qy), qw * qw + qx * qx - qy * qy - qz * qz
    if exact:
        yaw = np.array(list(map(math.atan2, num.tolist(), den.tolist())), dtype=np.float64)
    else:
        yaw = np.arctan2(num, den)
    heading = wrap_angle(yaw if frame == "ned" else math.pi / 2 - yaw)
    return np.where(ok, heading, math.nan)


def _speeds(vx: np.ndarray, vy: np.ndarray, *, exact: bool) -> np.ndarray:
    """Each row's speed, ``math.hypot`` row by row if ``exact`` (else ``np.hypot``, finite alike)."""
    if not exact:
        fast: np.ndarray = np.hypot(vx, vy)
        return fast
    return np.array(list(map(math.hypot, vx.tolist(), vy.tolist())), dtype=np.float64)


def _checked_records(
    cls: type[NavSample] | type[GroundTruth], n: int, columns: Sequence[Iterable[Any]]
) -> list[Message]:
    """Records of one type from columns already checked as its constructor checks them, field by field.

    The columns of :func:`odometry_rows` are checked whole (finite, stamps in range; the name and
    anything else on the first row, by the constructor itself), so each record's own check would
    repeat them row by row, at two thirds of the time a record takes. The records are made empty
    and filled one field at a time for all of them (``map`` of the slot's setter: loops in C); each
    is equal, field for field, to the one the constructor makes.
    """
    records: list[Message] = list(map(object.__new__, itertools.repeat(cls, n)))
    for name, column in zip(cls.__slots__, columns, strict=True):
        collections.deque(map(getattr(cls, name).__set__, records, column), maxlen=0)
    return records


def odometry_rows(
    store: Typestore, source: Source, ros1: bool, vehicle: str, choice: FrameChoice, truth: bool, first: Any
) -> Decoded | None:
    """An ``Odometry`` DR (read for its pose) or truth topic as columns.

    Args:
        store: The bag's typestore.
        source: The topic's messages.
        ros1: ROS1 serialisation (else CDR).
        vehicle: The vehicle.
        choice: The vehicle's ``frame`` setting.
        truth: A truth topic (else DR).
        first: The first message, deserialised by rosbags.

    Returns:
        The rows, or ``None`` to decode the topic message by message.
    """
    cols = _columns(store, source, ros1, _POSE + ((), _SPEED)[not truth], first)
    if cols is None:
        return None
    t, _, unstamped, first_unstamped = _times(source, cols)
    frame = detect_frame(str(first.header.frame_id), choice)
    x, y, z, qx, qy, qz, qw = (cols[f].astype(np.float64) for f in _POSE)
    north, east, depth = (x, y, z) if frame == "ned" else (y, x, -z)
    quaternion = (qx, qy, qz, qw)
    speed = () if truth else tuple(cols[f].astype(np.float64) for f in _SPEED)

    def exact(value: bool) -> list[np.ndarray]:
        # Screened on numpy's atan2 and hypot; the records get math's, as the one-by-one path
        # (the same finiteness, so the same screening; only inspect's counting never pays for math's).
        heading = _headings(quaternion, frame, exact=value)
        return [north, east, depth, heading, *([_speeds(*speed, exact=value)] if speed else [])]

    values = exact(False)
    if not (np.isfinite(np.stack(values)).all() and _stamps_ok(t)):
        return None
    cls: type[NavSample] | type[GroundTruth] = GroundTruth if truth else NavSample
    try:  # the vehicle's name (and anything else a record checks once) on the first row
        cls(float(t[0]), vehicle, *(float(v[0]) for v in values))
    except MessageError:
        return None

    def make() -> list[Message]:
        columns = [t.tolist(), itertools.repeat(vehicle, len(t)), *(v.tolist() for v in exact(True))]
        return _checked_records(cls, len(t), columns)

    n = len(t)
    group = (cls.__name__, vehicle, "")
    rows = TopicRows(source.topic, source.index, t, _seq(cols, n), [group] * n, [cls.__name__] * n, make)
    return Decoded(rows, frame, unstamped, first_unstamped)


def range_rows(store: Typestore, source: Source, ros1: bool, entry: RangeTopic, first: Any) -> Decoded | None:
    """An ``AcousticRange`` topic as columns.

    Args:
        store: The bag's typestore.
        source: The topic's messages.
        ros1: ROS1 serialisation (else CDR).
        entry: The topic's map entry (modem names, limit, noise).
        first: The first message, deserialised by rosbags.

    Returns:
        The rows, or ``None`` to decode the topic message by message.
    """
    cols = _columns(store, source, ros1, _RANGE, first)
    if cols is None:
        return None
    t, _, unstamped, first_unstamped = _times(source, cols)
    value = cols["range_m"].astype(np.float64)
    pairs = np.stack([cols["src"].astype(np.int64), cols["dest"].astype(np.int64)], axis=1)
    ends: dict[tuple[int, int], tuple[str, str, float]] = {}
    # A set, not np.unique: its first call imports numpy.ma (60 ms) to find a few links.
    for a, b in set(zip(pairs[:, 0].tolist(), pairs[:, 1].tolist(), strict=True)):
        src, dst = entry.names.get(a), entry.names.get(b)
        if range_rejection(0.0, src, dst) is not None or src is None or dst is None:
            return None
        ends[a, b] = (src, dst, entry.sigma_between(src, dst))
    ok = np.isfinite(value) & (value >= 0.0) & (value <= entry.max_range_m)
    if not (ok.all() and _stamps_ok(t)):
        return None
    which = [ends[a, b] for a, b in pairs.tolist()]
    try:
        RangeMeasurement(float(t[0]), which[0][0], which[0][1], float(value[0]), which[0][2])
    except MessageError:
        return None

    def make() -> list[Message]:
        return [
            RangeMeasurement(tt, s, d, v, sig)
            for tt, (s, d, sig), v in zip(t.tolist(), which, value.tolist(), strict=True)
        ]

    n = len(t)
    groups: list[tuple[str, str, str] | None] = [("RangeMeasurement", s, d) for s, d, _ in which]
    rows = TopicRows(source.topic, source.index, t, _seq(cols, n), groups, ["RangeMeasurement"] * n, make)
    return Decoded(rows, None, unstamped, first_unstamped)

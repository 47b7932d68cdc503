"""Decode a whole connection's messages at once when their layout is fixed: one ``np.frombuffer``.

rosbags deserialises one message at a time in Python (about 10 us each); a DR
topic of a day at 10 Hz is 864 000 of them. Most of the messages coopnav reads
(``Odometry``, ``AcousticRange``, ``NavSts``) hold numbers and a few strings
(``header.frame_id``) that one topic repeats in every message. When every
message of a connection has the same length and the same bytes in every string
field, each field sits at the same offset in every message, so the messages
joined are one array of a numpy structured dtype and each field is a column.

The layout comes from the type's definition (the bag's own, as rosbags parsed
it) and the first message's string lengths: ROS1 packs fields with no padding;
CDR (ROS2) aligns each number to its own size after the 4-byte encapsulation
header, a string is a ``uint32`` length (counting its NUL) and its bytes.
Anything else is left to rosbags (:func:`fixed_columns` returns ``None``): a
sequence field, big-endian CDR, messages of different lengths or string
contents. The first message is also deserialised by rosbags and every column
is checked against it bit for bit, so a layout computed wrong can never pass
silently; the tests check every message of every format.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from coopnav.io.bags.payloads import Payloads

#: numpy formats of ROS's fixed-size base types (little-endian, as ROS1 and CDR-LE store them).
_FORMATS = {
    "bool": "u1", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1", "int16": "<i2", "uint16": "<u2",
    "int32": "<i4", "uint32": "<u4", "int64": "<i8", "uint64": "<u8", "float32": "<f4", "float64": "<f8",
}  # fmt: skip
_CDR_HEADER = 4  # the encapsulation header before a CDR payload
_CDR_LE = b"\x00\x01"  # its first two bytes for plain little-endian CDR
_CDR_SLACK = 3  # a CDR payload may end in up to 3 bytes of padding (rosbags accepts as much)
_U32 = struct.Struct("<I")


class _NotFixedError(Exception):
    """The type or the first message has no layout one dtype describes."""


@dataclass(frozen=True, slots=True)
class Layout:
    """Where each fixed-size field of one message lies.

    Attributes:
        size: Bytes in each message.
        fields: Dotted field path to ``(offset, numpy format)``.
        strings: ``(offset, length)`` of each string field, length prefix included.
    """

    size: int
    fields: dict[str, tuple[int, str]]
    strings: tuple[tuple[int, int], ...]


#: Fields (and strings) this close (bytes) are gathered as one block: one gather of a few bytes more beats two.
_GAP = 16


def _align(pos: int, size: int, ros1: bool) -> int:
    return pos if ros1 else pos + (-pos % size)


@dataclass(slots=True)
class _Found:
    """Offsets gathered while walking a type's fields."""

    fields: dict[str, tuple[int, str]]
    strings: list[tuple[int, int]]


def _string(raw: bytes, pos: int, base: int, ros1: bool, found: _Found) -> int:
    pos = _align(pos, 4, ros1)
    if base + pos + 4 > len(raw):
        raise _NotFixedError
    n: int = _U32.unpack_from(raw, base + pos)[0]
    found.strings.append((base + pos, 4 + n))
    return pos + 4 + n


def _walk(store: Typestore, typename: str, raw: bytes, ros1: bool, state: tuple[int, str], found: _Found) -> int:
    """The position after ``typename``'s fields, recording each field's offset into ``found``."""
    pos, prefix = state
    base = 0 if ros1 else _CDR_HEADER
    fields = store.get_msgdef(typename).fields
    if not fields:  # CDR gives an empty struct a placeholder byte: not worth a rule of its own
        raise _NotFixedError
    for name, spec in fields:
        path = prefix + name
        kind, desc = cast("tuple[Nodetype, Any]", spec)  # rosbags types each node kind's desc apart
        if kind == Nodetype.NAME:
            pos = _walk(store, desc, raw, ros1, (pos, path + "."), found)
            continue
        count = 1
        if kind == Nodetype.ARRAY:
            (kind, desc), count = desc
        if kind != Nodetype.BASE:  # sequences, and arrays of messages
            raise _NotFixedError
        if desc[0] == "string":
            for _ in range(count):
                pos = _string(raw, pos, base, ros1, found)
            continue
        fmt = _FORMATS.get(desc[0])
        if fmt is None:
            raise _NotFixedError
        size = np.dtype(fmt).itemsize
        pos = _align(pos, size, ros1)
        if count == 1:
            found.fields[path] = (base + pos, fmt)
        pos += size * count
    return pos


def layout(store: Typestore, msgtype: str, first: bytes, ros1: bool) -> Layout | None:
    """The layout of one message, from its type and its string lengths.

    Args:
        store: The typestore the bag's messages are deserialised with.
        msgtype: The message type.
        first: One serialised message.
        ros1: ROS1 serialisation (else CDR).

    Returns:
        The layout, or ``None`` if the type or the message has no fixed layout.
    """
    if not ros1 and first[:2] != _CDR_LE:
        return None
    found = _Found({}, [])
    try:
        end = _walk(store, msgtype, first, ros1, (0, ""), found)
    except _NotFixedError:
        return None
    size = end if ros1 else _CDR_HEADER + end
    if not 0 <= len(first) - size <= (0 if ros1 else _CDR_SLACK):
        return None
    return Layout(len(first), found.fields, tuple(found.strings))


def _field(msg: Any, path: str) -> Any:
    for name in path.split("."):
        msg = getattr(msg, name)
    return msg


def _gathered(
    payloads: Payloads, fields: dict[str, tuple[int, str]], strings: Sequence[tuple[int, int]]
) -> dict[str, np.ndarray] | None:
    """Each field of every message, or ``None`` if a string differs from the first message's.

    The fields and strings next to each other (a header's stamp and frame, a pose) are gathered
    as one block: a gather's cost is mostly per message, not per byte, so an ``Odometry``'s
    header, frame names and pose cost one gather, not four.
    """
    spans = [(offset, offset + np.dtype(fmt).itemsize, path) for path, (offset, fmt) in fields.items()]
    spans += [(offset, offset + length, "") for offset, length in strings]  # "": a string, checked
    runs: list[list[tuple[int, int, str]]] = []
    for span in sorted(spans):
        if runs and span[0] <= max(end for _, end, _ in runs[-1]) + _GAP:
            runs[-1].append(span)
        else:
            runs.append([span])
    out: dict[str, np.ndarray] = {}
    for run in runs:
        first, last = run[0][0], max(end for _, end, _ in run)
        block = payloads.block(first, last - first)
        for start, end, _ in (span for span in run if not span[2]):
            part = block[:, start - first : end - first]
            if not (part == part[0]).all():  # every string (and its length) as in the first message
                return None
        named = [path for _, _, path in run if path]
        if not named:
            continue
        record = np.dtype({"names": named, "formats": [fields[p][1] for p in named],
                           "offsets": [fields[p][0] - first for p in named], "itemsize": last - first})  # fmt: skip
        # The block's rows seen as records of the fields at their offsets: each column a view, not a copy.
        rows = np.ascontiguousarray(block).view(record).reshape(-1)
        for path in named:
            out[path] = rows[path]
    return out


def fixed_columns(
    store: Typestore, msgtype: str, raws: Sequence[bytes], ros1: bool, wanted: Sequence[str], first: Any
) -> dict[str, np.ndarray] | None:
    """Some fields of every message of one connection as columns, if their layout is fixed.

    Args:
        store: The typestore the bag's messages are deserialised with.
        msgtype: Their type.
        raws: The serialised messages (at least one).
        ros1: ROS1 serialisation (else CDR).
        wanted: Dotted paths of the scalar fields to read (``"header.stamp.sec"``).
        first: ``raws[0]`` as rosbags deserialised it (the columns are checked against it).

    Returns:
        Field path to its column (the field's own numpy type), or ``None`` when the
        messages have no common fixed layout (decode them one by one).
    """
    payloads = raws if isinstance(raws, Payloads) else Payloads.of(raws)
    found = layout(store, msgtype, payloads[0], ros1)
    if found is None or any(path not in found.fields for path in wanted):
        return None
    if not (payloads.size == found.size).all():
        return None
    columns = _gathered(payloads, {p: found.fields[p] for p in wanted}, found.strings)
    if columns is None:
        return None
    for path, column in columns.items():  # the guard: the first row is what rosbags read, bit for bit
        if np.asarray(_field(first, path), dtype=column.dtype).tobytes() != column[:1].tobytes():
            return None
    return columns

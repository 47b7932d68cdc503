"""A ROS1 bag's raw messages straight from its chunks, in rosbags' order, without a Python call per message.

rosbags' ROS1 reader yields one message at a time: a heap merge over the
connections, a ``BytesIO`` seek and a parsed record header per message (about
5 us each). Its index already says where each message lies (``indexes``: per
connection, each message's time, chunk and offset, sorted by time), so this
reads each chunk once, decompresses it with rosbags' own decompressor, and cuts
each message's bytes out of it: a ROS1 message data record is a ``uint32``
header length, the header (``op=0x02``, ``conn``, ``time``), a ``uint32`` data
length and the data.

The order is rosbags': by time, ties by the connection's place in the list
asked for (its heap merge), then by index order. Anything unexpected (an offset
that does not hold a message data record, a length past the chunk's end, a
chunk that does not decompress) returns ``None``, and the caller reads the bag
through rosbags, which reports the damage in its own words.
"""

from __future__ import annotations

import io
import itertools
import mmap
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from io import BufferedIOBase

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.rosbag1.reader import Chunk, decompressors

from coopnav.io.bags.payloads import Payloads
from coopnav.io.bags.ros1index import index_tables

_U32 = struct.Struct("<I")
#: A message data record's ``op`` field, as ROS1 writes it: length 4, ``op=``, 0x02.
_OP_MSGDATA = _U32.pack(4) + b"op=\x02"
#: rosbags' decompressor of an uncompressed chunk (the identity): such a chunk is read straight into the buffer.
_PLAIN = decompressors["none"]
#: Bytes read from a message's offset when a few messages are read without their chunks
#: (:func:`_windows`): a coopnav range record is about 200 bytes, an Odometry's about 750.
_WINDOW = 4096


@dataclass(frozen=True, slots=True)
class RawMessages:
    """Messages of some connections, in bag order.

    Attributes:
        conn: Each message's connection, as its position in the list asked for.
        ns: Each message's bag time (ns).
        raws: Each message's bytes.
    """

    conn: np.ndarray
    ns: np.ndarray
    raws: Payloads


def u32_at(buf: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The little-endian ``uint32`` at each of some byte offsets of a buffer.

    Args:
        buf: The bytes (``uint8``).
        at: The offsets.

    Returns:
        The values, as ``int64``.
    """
    if len(buf) < 4:  # no 4 bytes to read anywhere: as an index past the end would
        if len(at):
            raise IndexError(f"a uint32 at {int(at[0])} of a {len(buf)}-byte buffer")
        return np.zeros(0, dtype=np.int64)
    # Each offset's 4 bytes as a row of a window view (no index per byte), read as one little-endian uint32.
    rows = sliding_window_view(buf, 4)[at]
    values: np.ndarray = rows.view("<u4").reshape(-1).astype(np.int64)
    return values


def _cut_each(chunk: np.ndarray, offsets: Sequence[int]) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`_cut`, one record at a time (records whose headers differ in length)."""
    out: list[tuple[int, int]] = []
    size = len(chunk)
    for off in offsets:
        if off + 4 > size:
            return None
        (hlen,) = _U32.unpack_from(chunk.data, off)
        start = off + 4 + hlen
        if start + 4 > size or chunk[off + 4 : start].tobytes().find(_OP_MSGDATA) < 0:
            return None
        (dlen,) = _U32.unpack_from(chunk.data, start)
        if start + 4 + dlen > size:
            return None
        out.append((start + 4, start + 4 + dlen))
    cut = np.array(out, dtype=np.int64).reshape(-1, 2)
    return cut[:, 0], cut[:, 1]


def _cut(buf: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Where the data of the message records at ``offsets`` in one decompressed chunk begin and end.

    ``None`` if not all of them are message records. Every record's header is checked to hold
    ``op=0x02`` where the first one's does: records of one writer share their header's layout;
    if they do not, each is read on its own.
    """
    size = len(buf)
    if not len(offsets) or int(offsets.max()) + 4 > size:
        return _cut_each(buf, offsets.tolist())
    hlen = u32_at(buf, offsets)
    first = int(offsets[0])
    at = buf[first + 4 : first + 4 + int(hlen[0])].tobytes().find(_OP_MSGDATA)
    at = at + 4 if at >= 0 else at
    starts = offsets + 4 + hlen
    if at < 0 or (hlen != hlen[0]).any() or int(starts.max()) + 4 > size:
        return _cut_each(buf, offsets.tolist())
    ops = buf[(offsets + at)[:, None] + np.arange(len(_OP_MSGDATA))]
    if not (ops == np.frombuffer(_OP_MSGDATA, dtype=np.uint8)).all():
        return _cut_each(buf, offsets.tolist())
    ends = starts + 4 + u32_at(buf, starts)
    if int(ends.max()) > size:
        return None
    return starts + 4, ends


def _cut_whole(buf: np.ndarray, offsets: np.ndarray, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`_cut` of every chunk's records at once, or ``None`` to cut them chunk by chunk.

    ``offsets`` are places in the whole buffer and ``limit`` each record's chunk end. When every
    record's header has the first one's length and ``op=0x02`` where the first one's has it (one
    writer's bag), this is what :func:`_cut` gives chunk by chunk, in one pass instead of one per
    chunk (a 6 h log has ~60 chunks); otherwise the chunks are cut one at a time, as before.
    """
    if not len(offsets) or (offsets + 4 > limit).any():
        return None
    hlen = u32_at(buf, offsets)
    starts = offsets + 4 + hlen
    if (hlen != hlen[0]).any() or (starts + 4 > limit).any():
        return None
    first = int(offsets[0])
    at = buf[first + 4 : int(starts[0])].tobytes().find(_OP_MSGDATA)
    if at < 0:
        return None
    ops = sliding_window_view(buf, len(_OP_MSGDATA))[offsets + 4 + at]
    if not (ops == np.frombuffer(_OP_MSGDATA, dtype=np.uint8)).all():
        return None
    ends = starts + 4 + u32_at(buf, starts)
    if (ends > limit).any():
        return None
    return starts + 4, ends


def _table(entries: Sequence[tuple[int, int, int]]) -> np.ndarray:
    """A connection's index entries ``(time, chunk position, offset)`` as an ``(n, 3)`` array."""
    flat = np.fromiter(itertools.chain.from_iterable(entries), dtype=np.int64, count=3 * len(entries))
    return flat.reshape(-1, 3)


def ros1_raw(reader: AnyReader, wanted: Sequence[Connection], *, first_only: bool = False) -> RawMessages | None:
    """Every message of some connections of an open ROS1 bag, in the order rosbags yields them.

    Args:
        reader: The open reader (one ROS1 bag).
        wanted: The connections, in the order rosbags would be asked for them.
        first_only: Only each connection's first message (what rosbags yields first of it alone).

    Returns:
        The messages, or ``None`` if the bag is not one this reads (read it with rosbags).
    """
    if reader.is2 or len(reader.readers) != 1:
        return None
    bag = reader.readers[0]
    indexed = index_tables(bag)
    indexes = getattr(bag, "indexes", None)
    chunks = getattr(bag, "chunks", None)
    bio = getattr(bag, "bio", None)
    if not isinstance(indexes, dict) or not isinstance(chunks, dict) or bio is None:
        return None
    if indexed is not None:  # read as arrays already
        tables = [indexed.get(c.id, np.zeros((0, 3), dtype=np.int64)) for c in wanted]
    else:
        tables = [_table(indexes.get(c.id, [])) for c in wanted]
    if first_only:
        tables = [t[:1] for t in tables]
    table = np.concatenate(tables) if tables else np.zeros((0, 3), dtype=np.int64)
    conn = np.concatenate([np.full(len(t), k, dtype=np.int64) for k, t in enumerate(tables)]) if tables else table[:, 0]
    within = np.concatenate([np.arange(len(t)) for t in tables]) if tables else table[:, 0]
    order = np.lexsort((within, conn, table[:, 0]))  # rosbags' heap merge: time, then connection, then index
    table, conn = table[order], conn[order]
    try:
        by_chunk = np.argsort(table[:, 1], kind="stable")
        bounds = np.flatnonzero(np.diff(table[by_chunk, 1], prepend=-1))
        groups = np.split(by_chunk, bounds[1:]) if len(by_chunk) else []
        needed = [int(table[rows[0], 1]) for rows in groups]
        few = _windows(bag, bio, chunks, needed, table)
        if few is not None:
            return RawMessages(conn, table[:, 0].copy(), few)
        buffer = _bag_chunks(bag, bio, chunks, needed, keep=not first_only)
        cut = _cut_chunks(buffer, table, groups, needed)
    except Exception:  # any failure here is rosbags' to report, in its words
        return None
    # The chunks end to end: each message is a place in them (payloads), not bytes of its own.
    return None if cut is None else RawMessages(conn, table[:, 0].copy(), Payloads(buffer.data, *cut))


def _cut_chunks(
    buffer: Joined, table: np.ndarray, groups: Sequence[np.ndarray], needed: Sequence[int]
) -> tuple[np.ndarray, np.ndarray] | None:
    """Each indexed message's start and size in the joined chunks, or ``None`` if one is not a message record.

    All at once when the records allow (:func:`_cut_whole`), else chunk by chunk (:func:`_cut`).
    ``groups`` are the rows of ``table`` in each chunk of ``needed`` (sorted by position).
    """
    if needed:
        spans = np.array([buffer.at[pos] for pos in needed], dtype=np.int64).reshape(-1, 2)
        of_row = np.searchsorted(np.array(needed, dtype=np.int64), table[:, 1])
        whole = _cut_whole(buffer.data, spans[of_row, 0] + table[:, 2], spans[of_row, 1])
        if whole is not None:
            return whole[0], whole[1] - whole[0]
    start = np.zeros(len(table), dtype=np.int64)
    size = np.zeros(len(table), dtype=np.int64)
    for rows, pos in zip(groups, needed, strict=True):
        base, end = buffer.at[pos]
        cut = _cut(buffer.data[base:end], table[rows, 2])
        if cut is None:
            return None
        start[rows], size[rows] = base + cut[0], cut[1] - cut[0]
    return start, size


def _windows(
    bag: object, bio: BufferedIOBase, chunks: Mapping[int, Chunk], needed: Sequence[int], table: np.ndarray
) -> Payloads | None:
    """A few messages read each on its own from uncompressed chunks, or ``None`` to read their chunks.

    ``inspect``'s modem ids and first poses want a range topic (spread through every chunk) or
    one message per topic: a few kilobytes of a bag of tens of megabytes. Each message's record
    is read in a window of :data:`_WINDOW` bytes from its offset, and cut as in a chunk. A read
    costs a seek and a call (about 2 us, the time to copy about 4 KiB), so a window costs about
    twice its bytes: the windows are read only if that is less than the chunks' bytes, no kept
    buffer has the chunks already, and every chunk is uncompressed (a compressed one must be
    decompressed whole). A record longer than its window gives ``None`` too.
    """
    kept = getattr(bag, "joined", None)
    if isinstance(kept, Joined) and all(pos in kept.at for pos in needed):
        return None
    if any(chunks[pos].decompressor is not _PLAIN for pos in needed):
        return None
    if 2 * len(table) * _WINDOW >= sum(chunks[pos].datasize for pos in needed):
        return None
    data = np.zeros(len(table) * _WINDOW, dtype=np.uint8)
    view = data.data
    got = np.zeros(len(table), dtype=np.int64)
    for k, (pos, offset) in enumerate(zip(table[:, 1].tolist(), table[:, 2].tolist(), strict=True)):
        chunk = chunks[pos]
        bio.seek(chunk.datapos + offset)
        got[k] = bio.readinto(view[k * _WINDOW : k * _WINDOW + max(0, min(_WINDOW, chunk.datasize - offset))])
    at = np.arange(len(table), dtype=np.int64) * _WINDOW
    cut = _cut(data, at)
    if cut is None or (cut[1] > at + got).any():
        return None
    return Payloads(data, cut[0], cut[1] - cut[0])


@dataclass(frozen=True, slots=True)
class Joined:
    """Some chunks decompressed end to end in one buffer.

    Attributes:
        data: The buffer (``uint8``).
        at: ``(start, end)`` in it of each chunk, by the chunk's position in the file.
    """

    data: np.ndarray
    at: dict[int, tuple[int, int]]


def _bag_chunks(bag: object, bio: BufferedIOBase, chunks: Mapping[int, Chunk], needed: Sequence[int], *,
                keep: bool) -> Joined:  # fmt: skip
    """The chunks at ``needed``: from the bag's kept buffer if it has them, else read.

    With ``keep``, every chunk of the bag is read and the buffer kept on the reader
    (:attr:`~coopnav.io.bags.ros1index.IndexedReader.joined`), so ``inspect``'s survey and
    its screening, which both want the whole bag, read each chunk once. Without it (one
    message of a connection) only the needed chunks are read, and nothing is kept.
    """
    kept = getattr(bag, "joined", None)
    if isinstance(kept, Joined) and all(pos in kept.at for pos in needed):
        return kept
    if not keep or not hasattr(bag, "joined"):
        return _chunks(bio, needed, chunks)
    whole = _chunks(bio, sorted(chunks), chunks)
    bag.joined = whole
    return whole


def _mapped(bio: BufferedIOBase, headers: Sequence[Chunk]) -> np.ndarray | None:
    """The whole bag file mapped read-only, if every chunk in ``headers`` is uncompressed and inside it.

    Reading a bag's chunks into a new buffer first touches every page of that buffer (the
    kernel zero-fills each 4 KiB page on its first write): measured in a fresh process on the
    6 h speed-bench bag (68 MB), 0.09-0.15 s, a fifth of the whole read. A mapping of the file
    reads its pages from the page cache as the columns are gathered, several pages per fault,
    and copies nothing. ``None`` (read the chunks instead) for a compressed chunk, a chunk past
    the file's end (a truncated bag: the read reports it) or a file that cannot be mapped.
    The one thing a read did better: a file cut shorter by another process *while* it is read
    ends the process with ``SIGBUS`` at the first missing page, where a read would get a short
    count and report a damaged bag; bags are not truncated in place while being read.
    """
    if not headers or any(h.decompressor is not _PLAIN for h in headers):
        return None
    try:
        mapping = mmap.mmap(bio.fileno(), 0, access=mmap.ACCESS_READ)
    except (OSError, ValueError, io.UnsupportedOperation):  # no descriptor, an empty file, a filesystem without mmap
        return None
    if any(h.datapos + h.datasize > len(mapping) for h in headers):
        mapping.close()
        return None
    # The array holds the mapping: it is unmapped when the last view of it goes.
    return np.frombuffer(mapping, dtype=np.uint8)


def _chunks(bio: BufferedIOBase, positions: Sequence[int], chunks: Mapping[int, Chunk]) -> Joined:
    """Chunks decompressed into one buffer: the file mapped if none is compressed, else read.

    Uncompressed chunks (what coopnav writes) are the bag file mapped (:func:`_mapped`), each
    chunk where it lies in the file. Otherwise the buffer is every chunk's bytes once: a
    compressed chunk is decompressed and copied in, an uncompressed one read from the file
    straight into its place (joining ``bytes`` read one by one copied a log's every byte once more).
    """
    headers = [chunks[pos] for pos in positions]
    mapped = _mapped(bio, headers)
    if mapped is not None:
        return Joined(
            mapped, {pos: (h.datapos, h.datapos + h.datasize) for pos, h in zip(positions, headers, strict=True)}
        )
    sizes: list[int] = []
    decompressed: dict[int, bytes] = {}
    for k, header in enumerate(headers):
        if header.decompressor is _PLAIN:
            sizes.append(header.datasize)
            continue
        bio.seek(header.datapos)
        decompressed[k] = header.decompressor(bio.read(header.datasize))
        sizes.append(len(decompressed[k]))
    ends = np.cumsum(sizes, dtype=np.int64).tolist()
    data = np.empty(ends[-1] if ends else 0, dtype=np.uint8)
    spans = list(zip([0, *ends[:-1]], ends, strict=True))
    view = data.data
    for k, (header, (a, b)) in enumerate(zip(headers, spans, strict=True)):
        if k in decompressed:
            data[a:b] = np.frombuffer(decompressed.pop(k), dtype=np.uint8)
            continue
        bio.seek(header.datapos)
        if bio.readinto(view[a:b]) != b - a:
            raise ValueError("the bag ends inside a chunk")
    return Joined(data, dict(zip(positions, spans, strict=True)))

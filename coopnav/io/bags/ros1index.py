"""A ROS1 bag's message index read into numpy arrays, not one Python tuple per message.

rosbags' ROS1 reader parses every index entry (a message's time and offset in
its chunk) into an ``IndexData`` tuple when it opens a bag: about 10 us each,
so over two seconds for a 15-minute log at 65 Hz, before any message is read.
:class:`IndexedReader` is that reader with the index data records parsed by
``np.frombuffer`` instead (each record is a header and ``count`` entries of
``uint32`` sec, ``uint32`` nsec, ``uint32`` offset). Everything else of the
bag (its header, connections, chunk infos, chunk headers) is still read by
rosbags, record by record, which costs nothing per message.

The entries are kept per connection as an ``(n, 3)`` ``int64`` table of
``(time ns, chunk position, offset)``, in the order rosbags sorts them (by time
only, ties in the order the index lists them), so a caller reading by the
table (:mod:`coopnav.io.bags.ros1raw`, the survey's counts) sees exactly the
messages rosbags would yield. rosbags' own per-message lists are made only for
a connection something asks rosbags to read (:class:`_IndexLists`).

An index data record that is not what ROS1 writes (another version, a length
that is not ``12 * count``, counts that disagree with the chunk infos) is a
``ReaderError``, as rosbags raises for a damaged index.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag1.reader import IndexData, ReaderError

_U32 = struct.Struct("<I")
#: An index entry as ROS1 writes it: time (sec, nsec) and the message record's offset in its chunk.
_ENTRY = np.dtype([("sec", "<u4"), ("nsec", "<u4"), ("offset", "<u4")])
_NS_PER_S = 1_000_000_000
_OP_INDEX_DATA = 0x04


def _fields(header: bytes) -> dict[str, bytes]:
    """A record header's ``name=value`` fields (each a ``uint32`` length and its bytes)."""
    out: dict[str, bytes] = {}
    pos = 0
    while pos + 4 <= len(header):
        (n,) = _U32.unpack_from(header, pos)
        field = header[pos + 4 : pos + 4 + n]
        name, eq, value = field.partition(b"=")
        if not eq or len(field) != n:
            raise ReaderError("an index data record's header is damaged")
        out[name.decode("ascii", "replace")] = value
        pos += 4 + n
    return out


def _u32(fields: Mapping[str, bytes], name: str) -> int:
    value = fields.get(name, b"")
    if len(value) != _U32.size:
        raise ReaderError(f"an index data record lacks its {name!r} field")
    return int(_U32.unpack(value)[0])


class _IndexLists(dict[int, list[IndexData]]):
    """rosbags' per-connection index lists, each made from its table when rosbags first asks for it."""

    def __init__(self, tables: Mapping[int, np.ndarray]) -> None:
        super().__init__()
        self._tables = tables

    def __missing__(self, conn: int) -> list[IndexData]:
        table = self._tables.get(conn)
        made = [] if table is None else list(map(IndexData, *(table[:, k].tolist() for k in range(3))))
        self[conn] = made
        return made


class IndexedReader(Reader1):
    """rosbags' ROS1 reader with its message index as numpy tables (module docstring).

    Attributes:
        tables: Connection id to its ``(n, 3)`` table of ``(time ns, chunk position, offset)``.
        joined: The bag's chunks decompressed, once something has read them all
            (:mod:`coopnav.io.bags.ros1raw` keeps them here until the bag is closed).
    """

    def __init__(self, path: str | Path) -> None:
        """Prepare to open a bag (opened by entering it, as rosbags' reader).

        Args:
            path: The ``.bag`` file.
        """
        super().__init__(path)
        self.tables: dict[int, np.ndarray] = {}
        self.joined: object | None = None
        self._blocks: list[tuple[int, int, np.ndarray]] = []

    def close(self) -> None:
        """Close the bag, letting go of its chunks."""
        self.joined = None
        super().close()

    def read_index_data(self, pos: int, indexes: dict[int, list[IndexData]]) -> None:
        """Read one index data record as an array, kept aside (``indexes`` stays empty; see :meth:`open`).

        Args:
            pos: The position of the chunk it indexes.
            indexes: rosbags' lists, left alone.

        Raises:
            ReaderError: If the record is not a version 1 index data record.
        """
        assert self.bio is not None
        head = self.bio.read(4)
        if len(head) != 4:
            raise ReaderError("the bag ends inside its index")
        header = self.bio.read(_U32.unpack(head)[0])
        fields = _fields(header)
        if fields.get("op") != bytes([_OP_INDEX_DATA]) or _u32(fields, "ver") != 1:
            raise ReaderError("expected a version 1 index data record")
        conn, count = _u32(fields, "conn"), _u32(fields, "count")
        size = self.bio.read(4)
        if len(size) != 4 or _U32.unpack(size)[0] != count * _ENTRY.itemsize:
            raise ReaderError("an index data record's length does not match its count")
        data = self.bio.read(count * _ENTRY.itemsize)
        if len(data) != count * _ENTRY.itemsize:
            raise ReaderError("the bag ends inside its index")
        self._blocks.append((conn, pos, np.frombuffer(data, dtype=_ENTRY)))

    def open(self) -> None:
        """Open the bag as rosbags does, then sort each connection's entries into its table.

        Raises:
            ReaderError: If the index is damaged or disagrees with the chunk infos.
        """
        self._blocks = []
        self.joined = None
        super().open()
        by_conn: dict[int, list[tuple[int, np.ndarray]]] = {}
        listed: dict[int, int] = {}
        for info in self.chunk_infos:
            for conn, n in info.connection_counts.items():
                listed[conn] = listed.get(conn, 0) + n
        for conn, pos, entries in self._blocks:
            by_conn.setdefault(conn, []).append((pos, entries))
        self._blocks = []
        tables: dict[int, np.ndarray] = {}
        for c in self.connections:
            table = _table(by_conn.get(c.id, []))
            listing = listed.get(c.id, 0)
            if len(table) != listing:
                raise ReaderError(f"the index holds {len(table)} messages of connection {c.id}, the chunks {listing}")
            # rosbags sorts by time alone (IndexData compares times), which keeps ties in index order.
            tables[c.id] = table[np.argsort(table[:, 0], kind="stable")]
        self.tables = tables
        self.indexes = _IndexLists(tables)
        self.connections = [Connection(*c[0:5], len(tables[c.id]), *c[6:]) for c in self.connections]


def _table(blocks: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """One connection's index data records (each its chunk's position and entries) as one table.

    Joined first, then converted once: a bag's index has a record per connection per chunk,
    hundreds of them, each only tens of entries.
    """
    if not blocks:
        return np.zeros((0, 3), dtype=np.int64)
    entries = np.concatenate([e for _, e in blocks])
    table = np.empty((len(entries), 3), dtype=np.int64)
    table[:, 0] = entries["sec"].astype(np.int64) * _NS_PER_S + entries["nsec"]
    table[:, 1] = np.repeat([pos for pos, _ in blocks], [len(e) for _, e in blocks])
    table[:, 2] = entries["offset"]
    return table


def index_tables(reader: object) -> dict[int, np.ndarray] | None:
    """A ROS1 reader's tables, if it is an :class:`IndexedReader` (``None`` for any other)."""
    return reader.tables if isinstance(reader, IndexedReader) else None

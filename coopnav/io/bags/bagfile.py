"""Where a bag is on disk, and opening it with one-line errors.

Formats, chosen by the path's suffix:

* ``.bag``: a ROS1 bag, one file;
* ``.db3``: a ROS2 bag with sqlite3 storage; ``.mcap``: a ROS2 bag with MCAP
  storage. A ROS2 bag is a directory (the storage file plus ``metadata.yaml``),
  so the path names the storage *file* and the bag is its stem:
  ``out/mission.mcap`` is the directory ``out/mission/`` holding
  ``mission.mcap`` and ``metadata.yaml``, which is what
  ``ros2 bag record -s mcap -o out/mission`` makes. Readers accept that same
  path, the directory itself, or the storage file inside it.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Collection, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.typesys.store import Typestore

from coopnav.errors import LogFormatError
from coopnav.io.bags.lazytypes import bag_typestore
from coopnav.io.bags.msgdefs import typestore
from coopnav.io.bags.ros1index import IndexedReader
from coopnav.io.inputs import os_error_message, stat_input
from coopnav.io.parsing import MAX_CHARS

BagFormat = Literal["ros1", "sqlite3", "mcap"]
SUFFIXES: dict[str, BagFormat] = {".bag": "ros1", ".db3": "sqlite3", ".mcap": "mcap"}
#: The largest ROS2 ``metadata.yaml`` read (rosbags reads it whole): it lists each topic in
#: about 330 bytes (3.3 kB for the 10 topics of a simulated mission), so this is room for 10 000.
MAX_METADATA_BYTES = MAX_CHARS
_DETAIL_CHARS = 200  # enough of rosbags' message to say what broke, short enough for one line


class BagError(LogFormatError):
    """A ROS bag is missing, damaged, or does not hold what its topic map says."""


def bag_format(path: Path) -> BagFormat | None:
    """The bag format a path's suffix names.

    Args:
        path: A path.

    Returns:
        The format, or ``None`` if the suffix names none.
    """
    return SUFFIXES.get(path.suffix.lower())


def ros2_directory(path: Path) -> Path:
    """The directory a ROS2 bag named by its storage file lives in.

    Args:
        path: ``out/mission.db3`` or ``out/mission.mcap``.

    Returns:
        ``out/mission``.
    """
    return path.with_suffix("")


def _status(path: Path) -> os.stat_result | None:
    # Through coopnav's one door for inputs: a FIFO, a device or a symlink loop is refused here.
    return stat_input(path, "", BagError, directory=True, missing_ok=True)


def locate(path: str | Path) -> tuple[Path, bool]:
    """Find the bag a path names, refusing anything that is not a regular file or a bag directory.

    Args:
        path: A ``.bag`` file, a ROS2 bag directory, its storage file, or the
            storage-file name the writer was given.

    Returns:
        ``(what to open, is_ros1)``.

    Raises:
        BagError: If there is no bag there, or the path (or a file of a ROS2 bag)
            is a FIFO, a device, a symlink loop or otherwise unreadable.
    """
    p = Path(path)
    st = _status(p)
    if st is not None and stat.S_ISDIR(st.st_mode):
        return _ros2(p), False
    fmt = bag_format(p)
    if fmt is None:
        raise BagError(f"{p}: not a bag; coopnav reads .bag (ROS1), .db3 or .mcap (ROS2) and .jsonl logs")
    if fmt == "ros1":
        if st is None:
            raise BagError(f"cannot read {p}: no such file")
        return p, True
    if st is not None:
        return _ros2(p.parent), False
    directory = ros2_directory(p)
    dst = _status(directory)
    if dst is not None and stat.S_ISDIR(dst.st_mode):
        return _ros2(directory), False
    raise BagError(f"cannot read {p}: no such bag (neither the file nor the directory {directory})")


def _ros2(directory: Path) -> Path:
    metadata = stat_input(directory / "metadata.yaml", "", BagError, missing_ok=True, max_bytes=MAX_METADATA_BYTES)
    if metadata is None:
        raise BagError(
            f"{directory}: no metadata.yaml, so not a complete ROS2 bag; if its recording was cut short, "
            f"run 'ros2 bag reindex {directory}'"
        )
    try:
        entries = sorted(directory.iterdir())
    except OSError as exc:
        raise BagError(os_error_message(directory, "", exc)) from None
    for entry in entries:  # rosbags opens what metadata.yaml lists (compressed or not): none may be a FIFO
        _status(entry)
    return directory


def damaged(path: str | Path, exc: BaseException) -> BagError:
    """The one-line error for a bag rosbags cannot read.

    Args:
        path: The bag.
        exc: What rosbags (or its storage library) raised.

    Returns:
        The error to raise.
    """
    detail = " ".join(str(exc).split())[:_DETAIL_CHARS] or type(exc).__name__
    return BagError(f"{path}: cannot read the bag ({detail}); it is corrupt or truncated: copy or record it again")


class _Reader(AnyReader):
    """rosbags' reader, its fallback typestore (coopnav's types) built only if rosbags asks for it.

    Its typestore is built as rosbags builds it, each distinct type definition parsed once and
    each function generated when first used (:mod:`coopnav.io.bags.lazytypes`).

    rosbags reads the fallback only for a bag that carries no type definitions of its own (an
    old ROS2 bag); every ROS1 bag and every bag coopnav writes carries them. Building the
    fallback imports rosbags' whole ROS distribution store (about 200 types, 0.6 s), which
    is most of the time a fresh process takes to read a small bag.
    """

    def __init__(self, where: Path, ros1: bool) -> None:
        self._ros1 = ros1
        super().__init__([where])

    @property
    def default_typestore(self) -> Typestore:  # rosbags reads this only when it needs the fallback
        """The store of coopnav's types for the bag's ROS generation (:func:`~coopnav.io.bags.msgdefs.typestore`)."""
        return typestore(self._ros1)

    @default_typestore.setter
    def default_typestore(self, value: Typestore | None) -> None:
        """Ignore rosbags' ``None``: the fallback is always coopnav's types."""

    def _open(self) -> None:
        """Rosbags' opening, its typestore built by :func:`~coopnav.io.bags.lazytypes.bag_typestore`."""
        assert self.stack
        for reader in self.readers:
            self.stack.enter_context(reader)
        connections = [c for reader in self.readers for c in reader.connections]
        self.typestore = bag_typestore(connections, self.is2, lambda: self.default_typestore)
        self.connections = connections


def _opened(where: Path, ros1: bool, *, indexed: bool) -> AnyReader:
    """An open rosbags reader of the bag, a ROS1 bag's index read as arrays if ``indexed`` (ros1index)."""
    reader = _Reader(where, ros1)
    if indexed:
        reader.readers = [IndexedReader(where)]
    reader.open()
    return reader


@contextmanager
def open_bag(path: str | Path) -> Iterator[AnyReader]:
    """Open a bag for reading, with coopnav's types as the fallback typestore.

    Args:
        path: As for :func:`locate`.

    Yields:
        The open reader.

    Raises:
        BagError: If the bag is missing or cannot be opened.
    """
    where, ros1 = locate(path)
    # rosbags and its storage back ends (sqlite, MCAP, zstd, lz4) raise a dozen
    # unrelated exception types on a damaged file; each means the same to a user.
    try:
        reader = _opened(where, ros1, indexed=ros1)
    except Exception as exc:
        if not ros1:
            raise damaged(path, exc) from None
        try:  # the index as arrays failed: rosbags' own reader, which gives its verdict in its words
            reader = _opened(where, ros1, indexed=False)
        except Exception as again:
            raise damaged(path, again) from None
    try:
        yield reader
    finally:
        reader.close()


def iter_raw(
    reader: AnyReader, path: str | Path, connections: Collection[Connection] | None = None
) -> Iterator[tuple[Connection, int, bytes]]:
    """Every raw (serialised) message of some connections, in bag order: the one guarded loop over a bag.

    Every read of a bag's messages goes through here, so a damaged bag is the
    same one-line :class:`BagError` whichever command reads it.

    Args:
        reader: An open reader.
        path: The bag, for messages.
        connections: The connections to read (``None``: all of them).

    Yields:
        ``(connection, bag time in ns, raw bytes)``.

    Raises:
        BagError: If the bag's data cannot be read.
    """
    try:
        it = reader.messages() if connections is None else reader.messages(connections=connections)
        while (item := next(it, None)) is not None:
            yield item
    except Exception as exc:  # as in open_bag: damaged data, whatever the layer that noticed
        raise damaged(path, exc) from None


def iter_messages(
    reader: AnyReader, path: str | Path, connections: Collection[Connection]
) -> Iterator[tuple[Connection, int, Any]]:
    """Every message of some connections, deserialised, in bag order.

    Args:
        reader: An open reader.
        path: The bag, for messages.
        connections: The connections to read (none: read nothing).

    Yields:
        ``(connection, bag time in ns, message)``.

    Raises:
        BagError: If a message cannot be read or decoded.
    """
    if not connections:
        return
    for conn, ns, raw in iter_raw(reader, path, connections):
        yield conn, ns, decode(reader, path, conn, raw)


def decode(reader: AnyReader, path: str | Path, conn: Connection, raw: bytes) -> Any:
    """One raw message (from :func:`iter_raw`) decoded.

    Args:
        reader: The open reader it came from.
        path: The bag, for messages.
        conn: Its connection.
        raw: Its bytes.

    Returns:
        The message.

    Raises:
        BagError: If the payload cannot be decoded.
    """
    try:
        return reader.deserialize(raw, conn.msgtype)
    except Exception as exc:  # as in open_bag
        raise damaged(path, exc) from None

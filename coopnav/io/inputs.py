"""The one door every input path a user gives passes through.

A path is checked with :func:`os.stat` before anything opens it, because
opening is where a hostile path does harm: a FIFO blocks ``open`` forever
waiting for a writer, and a device reads without end. So only a regular file
(or, where the caller allows it, a directory: a ROS2 bag) gets past
:func:`check_input`, and :func:`read_input_bytes` opens with ``O_NONBLOCK`` and
checks the opened file again, in case the path was swapped between the two.
The same check refuses a missing path, a symlink loop (``ELOOP``, which
``pathlib`` reports as a missing file), a name longer than the file system
allows, a file the user may not read (asked with :func:`os.access`, so a bag
is not reported as damaged when it is only unreadable) and, where the caller
sets a limit, a file too large to be what it claims. Each refusal is one line
naming the path and the fix, raised as the caller's error class
(:class:`~coopnav.errors.ConfigError` for configuration files,
:class:`~coopnav.errors.LogFormatError` for logs), so each subsystem keeps its
one error class.

Text inputs are UTF-8; a leading byte-order mark (which some Windows editors
write) is dropped, since it carries no content, and nothing else is changed.
Inputs are only ever read.
"""

from __future__ import annotations

import errno
import os
import stat
from io import BufferedReader
from pathlib import Path

from coopnav.errors import CoopnavError

#: The longest file name POSIX file systems allow (ext4, XFS, APFS, btrfs: NAME_MAX), for messages.
NAME_MAX = 255
#: UTF-8's encoding of U+FEFF, the byte-order mark.
UTF8_BOM = b"\xef\xbb\xbf"
# O_NONBLOCK exists on POSIX only; where it is missing there are no FIFOs to block on either.
_OPEN_FLAGS = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISDIR, "a directory"),
)
_MISSING = (errno.ENOENT, errno.ENOTDIR)


def _named(path: Path, what: str) -> str:
    return f"{what} {path}" if what else str(path)


def _too_long(path: Path, named: str) -> str:
    longest = max(path.parts, key=len, default="")
    if len(longest) > NAME_MAX:
        return (
            f"cannot read {named}: a path component is {len(longest)} characters, more than the "
            f"{NAME_MAX} a file name may have; shorten it"
        )
    return f"cannot read {named}: the path is {len(str(path))} characters, longer than the system allows; shorten it"


def os_error_message(path: Path, what: str, exc: OSError) -> str:
    """The one-line message for an operating-system error on an input.

    Args:
        path: The input.
        what: What it is, for messages (e.g. ``"topic map"``; empty: just the path).
        exc: The error.

    Returns:
        The message.
    """
    named = _named(path, what)
    if exc.errno == errno.ELOOP:
        return f"cannot read {named}: symlink loop (a link that leads back to itself); point it at a real file"
    if exc.errno == errno.ENAMETOOLONG:
        return _too_long(path, named)
    if exc.errno in (errno.EACCES, errno.EPERM):
        return f"cannot read {named}: permission denied; make it readable (chmod +r) or copy it somewhere readable"
    if exc.errno in _MISSING:
        return f"cannot read {named}: {exc.strerror}; check the path"
    return f"cannot read {named}: {exc.strerror or exc}"


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "a special file")


def stat_input(
    path: str | Path,
    what: str,
    error: type[CoopnavError],
    *,
    directory: bool = False,
    missing_ok: bool = False,
    max_bytes: int | None = None,
) -> os.stat_result | None:
    """Check an input path without opening it.

    Args:
        path: The input.
        what: What it is, for messages (empty: just the path).
        error: The error class to raise.
        directory: Whether a directory is acceptable (a ROS2 bag).
        missing_ok: Return ``None`` for a path that does not exist, so the
            caller can look elsewhere or say so in its own words.
        max_bytes: The largest regular file accepted (``None``: any).

    Returns:
        The path's status (symlinks followed), or ``None`` if it is missing and
        ``missing_ok`` is set.

    Raises:
        CoopnavError: ``error``, if the path is missing, a symlink loop, too
            long, unreadable, neither a regular file nor an allowed directory, or
            a file larger than ``max_bytes``.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        if missing_ok and exc.errno in _MISSING:
            return None
        raise error(os_error_message(p, what, exc)) from None
    except ValueError:  # an embedded NUL byte, which no path may hold
        raise error(f"cannot read {_named(p, what)!r}: the path holds a NUL byte; give a real path") from None
    if stat.S_ISREG(st.st_mode) or (directory and stat.S_ISDIR(st.st_mode)):
        # Asked here, not left to the opener: rosbags would report an unreadable bag as a damaged one.
        if not os.access(p, os.R_OK | (os.X_OK if stat.S_ISDIR(st.st_mode) else 0)):
            raise error(os_error_message(p, what, PermissionError(errno.EACCES, os.strerror(errno.EACCES))))
        if max_bytes is not None and stat.S_ISREG(st.st_mode) and st.st_size > max_bytes:
            raise error(_too_big(p, what, st.st_size, max_bytes))
        return st
    wanted = "a regular file or a directory" if directory else "a regular file"
    raise error(f"cannot read {_named(p, what)}: it is {_kind(st.st_mode)}, not {wanted}; give {wanted}")


def check_input(path: str | Path, what: str, error: type[CoopnavError], *, directory: bool = False) -> Path:
    """Require an input path to be a readable regular file (or an allowed directory), before opening it.

    Args:
        path: The input.
        what: What it is, for messages (empty: just the path).
        error: The error class to raise.
        directory: Whether a directory is acceptable.

    Returns:
        The path.

    Raises:
        CoopnavError: ``error``, as for :func:`stat_input`.
    """
    stat_input(path, what, error, directory=directory)
    return Path(path)


def is_directory(path: str | Path, error: type[CoopnavError]) -> bool:
    """Whether an input path is a directory (``False`` if it is missing), without opening it.

    Args:
        path: The input.
        error: The error class to raise.

    Returns:
        ``True`` for a directory, ``False`` for a regular file or a missing path.

    Raises:
        CoopnavError: ``error``, for a FIFO, a device, a symlink loop or another path :func:`stat_input` refuses.
    """
    st = stat_input(path, "", error, directory=True, missing_ok=True)
    return st is not None and stat.S_ISDIR(st.st_mode)


def open_input(path: str | Path, what: str, error: type[CoopnavError], max_bytes: int | None = None) -> BufferedReader:
    """Open a regular file for reading in binary, after :func:`check_input`, without ever blocking on a pipe.

    Args:
        path: The file.
        what: What it is, for messages (empty: just the path).
        error: The error class to raise.
        max_bytes: The largest size accepted (``None``: any).

    Returns:
        The open file (the caller closes it).

    Raises:
        CoopnavError: ``error``, if the path is refused, cannot be opened, or is larger than ``max_bytes``.
    """
    p = Path(path)
    stat_input(p, what, error, max_bytes=max_bytes)
    try:
        fd = os.open(p, _OPEN_FLAGS)
    except OSError as exc:
        raise error(os_error_message(p, what, exc)) from None
    fh = os.fdopen(fd, "rb")
    st = os.fstat(fh.fileno())  # the opened file, in case the path was swapped since stat_input
    if not stat.S_ISREG(st.st_mode):
        fh.close()
        raise error(f"cannot read {_named(p, what)}: it is {_kind(st.st_mode)}, not a regular file; give a file")
    if max_bytes is not None and st.st_size > max_bytes:
        fh.close()
        raise error(_too_big(p, what, st.st_size, max_bytes))
    return fh


def read_input_bytes(path: str | Path, what: str, error: type[CoopnavError], max_bytes: int | None = None) -> bytes:
    """Read a regular file whole, after :func:`check_input`, without ever blocking on a pipe.

    Args:
        path: The file.
        what: What it is, for messages (empty: just the path).
        error: The error class to raise.
        max_bytes: The largest size accepted (``None``: any).

    Returns:
        The contents.

    Raises:
        CoopnavError: ``error``, if the path is refused, cannot be read, or is larger than ``max_bytes``.
    """
    p = Path(path)
    with open_input(p, what, error, max_bytes) as fh:
        try:
            data = fh.read() if max_bytes is None else fh.read(max_bytes + 1)
        except OSError as exc:
            raise error(os_error_message(p, what, exc)) from None
    if max_bytes is not None and len(data) > max_bytes:  # it grew while being read
        raise error(_too_big(p, what, len(data), max_bytes))
    return data


def _too_big(path: Path, what: str, size: int, limit: int) -> str:
    return f"cannot read {_named(path, what)}: {size} bytes, more than the {limit} accepted; is it the right file?"


def _bad_byte(data: bytes, exc: UnicodeDecodeError) -> tuple[int, int, int]:
    """``(line, column, byte)`` of the first byte that is not UTF-8."""
    line = data.count(b"\n", 0, exc.start) + 1
    column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
    return line, column, data[exc.start]


def decode_text(data: bytes, path: str | Path, what: str, error: type[CoopnavError]) -> str:
    """UTF-8 bytes as text, without a leading byte-order mark.

    Args:
        data: The bytes.
        path: Where they came from, for messages.
        what: What it is, for messages (empty: just the path).
        error: The error class to raise.

    Returns:
        The text.

    Raises:
        CoopnavError: ``error``, naming the line and column of the first byte that is not UTF-8.
    """
    body = data.removeprefix(UTF8_BOM)
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, column, byte = _bad_byte(body, exc)
        raise error(
            f"{_named(Path(path), what)} is not UTF-8 text (line {line}, column {column}: byte 0x{byte:02x}); "
            "save it as UTF-8"
        ) from None


def decode_line(raw: bytes, where: str, error: type[CoopnavError]) -> str:
    """One line of a line-oriented file (JSON Lines) as text, so a stray byte costs that line only.

    Args:
        raw: The line's bytes (a leading byte-order mark, if the file had one, already dropped).
        where: ``file:line``, for messages.
        error: The error class to raise.

    Returns:
        The text.

    Raises:
        CoopnavError: ``error``, naming the column of the first byte that is not UTF-8.
    """
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        _, column, byte = _bad_byte(raw, exc)
        raise error(f"{where}: not UTF-8 text (column {column}: byte 0x{byte:02x}); the line is corrupt") from None


def read_input_text(path: str | Path, what: str, error: type[CoopnavError], max_bytes: int | None = None) -> str:
    """Read a UTF-8 text file whole (:func:`read_input_bytes`, then :func:`decode_text`).

    Args:
        path: The file.
        what: What it is, for messages (empty: just the path).
        error: The error class to raise.
        max_bytes: The largest size accepted (``None``: any).

    Returns:
        The text, without a leading byte-order mark.

    Raises:
        CoopnavError: ``error``, as for :func:`read_input_bytes` and :func:`decode_text`.
    """
    return decode_text(read_input_bytes(path, what, error, max_bytes), path, what, error)

"""Outputs that appear whole or not at all.

Every file coopnav writes goes to a temporary file in the destination's own
directory and is then renamed over the destination (``os.replace`` is atomic
on POSIX and Windows), so a crash or an error never leaves a half-written
result (nor a directory it created for it). Several files that belong
together are published by :mod:`coopnav.io.publish`. Figures arrive here as bytes, rendered by
:mod:`coopnav.plots.render`, so writing a file never loads matplotlib.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from coopnav.errors import OutputError

#: The longest file name common file systems (ext4, XFS, APFS, NTFS) store, in bytes.
NAME_MAX = 255
#: How much of an over-long name an error shows.
_SHOWN_CHARS = 40


def current_umask() -> int:
    """The process umask (read by setting it, so set straight back)."""
    umask = os.umask(0)
    os.umask(umask)
    return umask


def new_file_mode(dest: Path) -> int:
    """The mode a plain ``open(dest, "w")`` would leave: the old file's, or 0666 less the umask."""
    try:
        return stat.S_IMODE(dest.stat().st_mode)
    except FileNotFoundError:
        return 0o666 & ~current_umask()


def missing_parents(path: Path) -> list[Path]:
    """The ancestors of ``path`` that do not exist yet, nearest first (what a failed write must remove).

    Args:
        path: A file or directory about to be written.

    Returns:
        The directories ``mkdir(parents=True)`` would create.
    """
    missing: list[Path] = []
    for parent in path.parents:
        if parent.exists() or parent.is_symlink():
            break
        missing.append(parent)
    return missing


def path_problem(path: Path) -> str | None:
    """Why nothing can be written at ``path`` whatever the permissions, and the fix.

    Args:
        path: A file or directory about to be written.

    Returns:
        ``"<problem>; <fix>"`` for a name longer than :data:`NAME_MAX` or a
        file where a directory is needed, else ``None``.
    """
    for part in path.parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            return (f"a name of {size} bytes ({part[:_SHOWN_CHARS]}...) is longer than the {NAME_MAX} "
                    "a file system allows; choose a shorter name")  # fmt: skip
    above = next((p for p in path.parents if p.exists()), None)
    if above is not None and not above.is_dir():
        return f"{above} is a file, not a directory; choose another path"
    return None


def remove_empty(directories: list[Path]) -> None:
    """Remove the directories a failed write created, nearest first, while they are empty.

    Args:
        directories: :func:`missing_parents` of the output, taken before writing.
    """
    for directory in directories:
        try:
            directory.rmdir()
        except OSError:
            return  # not empty (or not ours to remove): neither are its parents


#: What to do about the errors that a writable path does not cure.
_FIXES = {
    errno.ENOSPC: "free some space or choose another disk",
    errno.EFBIG: "raise the file-size limit (ulimit -f) or choose another disk",
    errno.ENAMETOOLONG: "choose a shorter path",
}


def output_error(dest: Path, exc: OSError) -> OutputError:
    """The one-line error for an output that cannot be written.

    Args:
        dest: The destination.
        exc: The operating system's error.

    Returns:
        The error to raise.
    """
    fix = _FIXES.get(exc.errno or 0, "choose a writable path")
    return OutputError(f"cannot write {dest}: {exc.strerror or exc}; {fix}")


@contextlib.contextmanager
def atomic_writer(path: str | Path) -> Iterator[BinaryIO]:
    """A binary file that becomes ``path`` only when the block ends cleanly, creating parent directories.

    What the block writes streams to a temporary file beside the destination, so an output
    of any size is never held in memory; it is renamed over the destination at the end. The
    file gets the permissions a plain write would give it (an existing file keeps its mode),
    not the private mode of a temporary file.

    Args:
        path: Destination file.

    Yields:
        The file to write.

    Raises:
        OutputError: If the file cannot be written; the destination is untouched and the
            directories made for it are removed (also when the block raises).
    """
    dest = Path(path)
    problem = path_problem(dest)
    if problem is not None:
        raise OutputError(f"cannot write {dest}: {problem}")
    created = missing_parents(dest)
    tmp: str | None = None
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
        with os.fdopen(fd, "wb") as fh:
            yield fh
        os.chmod(tmp, new_file_mode(dest))
        os.replace(tmp, dest)
    except BaseException as exc:
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        remove_empty(created)
        if isinstance(exc, OSError):
            raise output_error(dest, exc) from exc
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_writer`).

    Args:
        path: Destination file.
        data: The complete contents.

    Returns:
        The destination path.

    Raises:
        OutputError: If the file cannot be written; the destination is untouched.
    """
    with atomic_writer(path) as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically.

    Args:
        path: Destination file.
        text: The complete contents.

    Returns:
        The destination path.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))

"""Outputs that appear whole or not at all.

Every file coopnav writes goes to a temporary file in the destination's own
directory and is then renamed over the destination (``os.replace`` is atomic
on POSIX and Windows), so a crash or an error never leaves a half-written
result. Several files that belong together are staged and moved in only once
all of them have been produced. Figures arrive here as bytes, rendered by
:mod:`coopnav.plots.render`, so writing a file never loads matplotlib.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from coopnav.errors import OutputError


def new_file_mode(dest: Path) -> int:
    """The mode a plain ``open(dest, "w")`` would leave: the old file's, or 0666 less the umask."""
    try:
        return stat.S_IMODE(dest.stat().st_mode)
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def output_error(dest: Path, exc: OSError) -> OutputError:
    """The one-line error for an output that cannot be written.

    Args:
        dest: The destination.
        exc: The operating system's error.

    Returns:
        The error to raise.
    """
    return OutputError(f"cannot write {dest}: {exc.strerror or exc}; choose a writable path")


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, creating parent directories.

    The file gets the permissions a plain write would give it (an existing
    file keeps its mode), not the private mode of a temporary file.

    Args:
        path: Destination file.
        data: The complete contents.

    Returns:
        The destination path.

    Raises:
        OutputError: If the file cannot be written; the destination is untouched.
    """
    dest = Path(path)
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    except OSError as exc:
        raise output_error(dest, exc) from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, new_file_mode(dest))
        os.replace(tmp, dest)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise output_error(dest, exc) from exc
        raise
    return dest


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically.

    Args:
        path: Destination file.
        text: The complete contents.

    Returns:
        The destination path.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def staged_directory(dest: str | Path) -> Iterator[Path]:
    """Stage files for ``dest`` and move them all in only if the block succeeds.

    Files already in ``dest`` that the block does not produce are left alone.

    Args:
        dest: The destination directory.

    Yields:
        A temporary directory to write into.
    """
    target = Path(dest)
    target.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".staging.", dir=target))
    try:
        yield stage
        for item in sorted(stage.rglob("*")):
            if item.is_file():
                final = target / item.relative_to(stage)
                final.parent.mkdir(parents=True, exist_ok=True)
                os.replace(item, final)
    finally:
        shutil.rmtree(stage, ignore_errors=True)

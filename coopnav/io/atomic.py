"""Outputs that appear whole or not at all.

Every file coopnav writes goes to a temporary file in the destination's own
directory and is then renamed over the destination (``os.replace`` is atomic
on POSIX and Windows), so a crash or an error never leaves a half-written
result. Several files that belong together are staged and moved in only once
all of them have been produced.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol

from matplotlib.backend_bases import FigureCanvasBase

from coopnav.errors import OutputError


class _SavesFigures(Protocol):
    def savefig(self, fname: io.BytesIO, *, format: str, dpi: int) -> None: ...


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


def figure_format(path: str | Path) -> str:
    """The figure format a path's suffix names, checked before any work is done.

    Args:
        path: Where a figure will be written.

    Returns:
        The format (``"png"``, ``"svg"``, ``"pdf"``, ...).

    Raises:
        OutputError: If matplotlib cannot write that format.
    """
    return _checked_format(Path(path).suffix, str(path))


def _checked_format(fmt: str, where: str) -> str:
    name = fmt.lstrip(".").lower()
    supported = FigureCanvasBase.get_supported_filetypes()
    if name not in supported:
        raise OutputError(f"cannot write a figure to {where}: use one of .{', .'.join(sorted(supported))}")
    return name


def figure_bytes(fig: _SavesFigures, fmt: str = "png", dpi: int = 120) -> bytes:
    """Render a matplotlib figure to bytes.

    Args:
        fig: A matplotlib ``Figure``.
        fmt: The format, as a name or a suffix (``"png"``, ``".svg"``).
        dpi: Resolution for raster formats.

    Returns:
        The encoded figure.

    Raises:
        OutputError: If matplotlib cannot write that format.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format=_checked_format(fmt or "png", f"a {fmt!r} file"), dpi=dpi)
    return buf.getvalue()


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

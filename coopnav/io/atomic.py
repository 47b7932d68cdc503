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
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol


class _SavesFigures(Protocol):
    def savefig(self, fname: io.BytesIO, *, format: str, dpi: int) -> None: ...


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, creating parent directories.

    Args:
        path: Destination file.
        data: The complete contents.

    Returns:
        The destination path.
    """
    dest = Path(path)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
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


def figure_bytes(fig: _SavesFigures, suffix: str, dpi: int = 120) -> bytes:
    """Render a matplotlib figure to bytes in the format its file suffix names.

    Args:
        fig: A matplotlib ``Figure``.
        suffix: File suffix such as ``".png"`` or ``".svg"``.
        dpi: Resolution for raster formats.

    Returns:
        The encoded figure.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format=suffix.lstrip(".") or "png", dpi=dpi)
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

"""Figures to bytes: the one place a matplotlib figure becomes a file's contents.

Writing the bytes is :mod:`coopnav.io.atomic`'s job; keeping the rendering
here means reading or writing a log never loads matplotlib.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Protocol

from matplotlib.backend_bases import FigureCanvasBase

from coopnav.errors import OutputError


class _SavesFigures(Protocol):
    def savefig(self, fname: io.BytesIO, *, format: str, dpi: int) -> None: ...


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

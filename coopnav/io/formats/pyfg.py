"""Read and write planar PyFG files (PyFactorGraph's text format) as :class:`~.pyfg_graph.PyfgGraph`.

Each line is a tag and space-separated fields::

    VERTEX_SE2 t name x y theta
    VERTEX_XY name x y
    VERTEX_SE2:PRIOR t name x y theta c_xx c_xy c_xt c_yy c_yt c_tt
    VERTEX_XY:PRIOR t name x y c_xx c_xy c_yy
    EDGE_SE2 t base to dx dy dtheta c_xx c_xy c_xt c_yy c_yt c_tt
    EDGE_SE2_XY t pose landmark dx dy c_xx c_xy c_yy
    EDGE_RANGE t a b distance variance

Numbers are written with Python's ``repr``, the shortest text that reads back
as the same float64 (Python guarantees ``float(repr(x)) == x``), so writing then
reading a graph is exact, bit for bit: PyFactorGraph's own writer rounds to 6-9
decimals instead. PyFactorGraph's reader takes these files unchanged (it reads
numbers with ``float``). Reading is stricter than PyFactorGraph: every line must
be whole and its numbers finite, or reading stops with one line naming
``file:line`` and the fix (a dropped edge would silently cut a robot's chain,
so bad lines are not skipped). Blank lines and ``#`` comments are allowed on
reading and never written. 3D graphs (``VERTEX_SE3:QUAT``, ...) are refused:
coopnav's vehicles are planar plus depth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from coopnav.errors import LogFormatError
from coopnav.io.atomic import atomic_write_text
from coopnav.io.formats.pyfg_graph import (
    LandmarkEdge,
    LandmarkPrior,
    LandmarkVertex,
    PoseEdge,
    PosePrior,
    PoseVertex,
    PyfgGraph,
    RangeEdge,
    is_landmark,
    split_name,
)
from coopnav.io.inputs import read_input_text

#: The suffix PyFG files conventionally have (CORA's and the benchmarks' ``factor_graph.pyfg``).
PYFG_SUFFIX = ".pyfg"

#: Field kinds: ``t`` a time, ``p`` a pose name, ``l`` a landmark name, ``n`` a name of either
#: kind, ``f`` a number, ``v`` a variance (> 0), ``d`` a distance (>= 0).
_LAYOUTS: dict[str, tuple[type[Any], str]] = {
    "VERTEX_SE2": (PoseVertex, "tpfff"),
    "VERTEX_XY": (LandmarkVertex, "lff"),
    "VERTEX_SE2:PRIOR": (PosePrior, "tpfff" + "f" * 6),
    "VERTEX_XY:PRIOR": (LandmarkPrior, "tlff" + "f" * 3),
    "EDGE_SE2": (PoseEdge, "tppfff" + "f" * 6),
    "EDGE_SE2_XY": (LandmarkEdge, "tplff" + "f" * 3),
    "EDGE_RANGE": (RangeEdge, "tnndv"),
}
_FIELD_OF = {PoseVertex: "poses", LandmarkVertex: "landmarks", PosePrior: "pose_priors",
             LandmarkPrior: "landmark_priors", PoseEdge: "pose_edges", LandmarkEdge: "landmark_edges",
             RangeEdge: "ranges"}  # fmt: skip
_TAG_OF = {cls: tag for tag, (cls, _) in _LAYOUTS.items()}
#: How many leading fields of each record are scalars; the rest form its covariance tuple.
_COV_SIZES = {PosePrior: 6, LandmarkPrior: 3, PoseEdge: 6, LandmarkEdge: 3}
_3D_PREFIXES = ("VERTEX_SE3", "VERTEX_XYZ", "EDGE_SE3")


def _number(text: str, where: str, kind: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise LogFormatError(f"{where}: {text!r} is not a number; repair or remove the line") from None
    if not math.isfinite(value):
        raise LogFormatError(f"{where}: {text!r} is not finite; repair or remove the line")
    if kind == "v" and value <= 0.0:
        raise LogFormatError(f"{where}: range variance {text} must be > 0; repair or remove the line")
    if kind == "d" and value < 0.0:
        raise LogFormatError(f"{where}: range distance {text} is negative; repair or remove the line")
    return value


def _name(text: str, where: str, kind: str) -> str:
    parts = split_name(text)
    if parts is None:
        raise LogFormatError(
            f"{where}: {text!r} is not a PyFG variable name; use a capital letter and an index (A0, B12, L3)"
        )
    if kind == "p" and is_landmark(text):
        raise LogFormatError(f"{where}: {text!r} names a landmark (L) where a pose is expected; use A-Z without L")
    if kind == "l" and not is_landmark(text):
        raise LogFormatError(f"{where}: {text!r} names a pose where a landmark (L0, L1, ...) is expected")
    return text


def parse_line(line: str, where: str) -> Any:
    """One PyFG line as its record.

    Args:
        line: The line, without its newline; not blank, not a comment.
        where: ``file:line``, for messages.

    Returns:
        A :class:`~.pyfg_graph.PoseVertex`, :class:`~.pyfg_graph.RangeEdge`, ...

    Raises:
        LogFormatError: If the tag is unknown or 3D, or a field is missing, extra or invalid.
    """
    tag, *fields = line.split()
    layout = _LAYOUTS.get(tag)
    if layout is None:
        if tag.startswith(_3D_PREFIXES):
            raise LogFormatError(f"{where}: {tag} is a 3D PyFG line; coopnav reads planar (SE2) graphs only")
        known = ", ".join(_LAYOUTS)
        raise LogFormatError(f"{where}: unknown PyFG tag {tag[:40]!r}; use one of {known}")
    cls, kinds = layout
    if len(fields) != len(kinds):
        raise LogFormatError(
            f"{where}: {tag} has {len(fields)} fields, expected {len(kinds)}; the line is truncated or damaged"
        )
    values: list[Any] = [
        _name(text, where, kind) if kind in "pln" else _number(text, where, kind)
        for text, kind in zip(fields, kinds, strict=True)
    ]
    size = _COV_SIZES.get(cls)
    if size is not None:
        values = [*values[:-size], tuple(values[-size:])]
    return cls(*values)


def parse_pyfg(text: str, source: str) -> PyfgGraph:
    """Parse a PyFG file's text.

    Args:
        text: The text.
        source: The file's name, for messages.

    Returns:
        The graph.

    Raises:
        LogFormatError: At the first bad line (see :func:`parse_line`), or for a
            pose or landmark declared twice.
    """
    found: dict[str, list[Any]] = {name: [] for name in _FIELD_OF.values()}
    declared: dict[str, int] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source}:{number}"
        record = parse_line(line, where)
        if isinstance(record, PoseVertex | LandmarkVertex):
            first = declared.setdefault(record.name, number)
            if first != number:
                raise LogFormatError(f"{where}: {record.name} is declared again (first at line {first}); keep one")
        found[_FIELD_OF[type(record)]].append(record)
    return PyfgGraph(**{name: tuple(records) for name, records in found.items()})


def read_pyfg(path: str | Path) -> PyfgGraph:
    """Read a planar PyFG file through the input door (:mod:`coopnav.io.inputs`).

    Args:
        path: The file.

    Returns:
        The graph.

    Raises:
        LogFormatError: If the file cannot be read or a line is bad (see :func:`parse_pyfg`).
    """
    return parse_pyfg(read_input_text(path, "PyFG file", LogFormatError), str(path))


def _text(value: object) -> str:
    return repr(float(value)) if isinstance(value, float | int) else str(value)


def _line(record: Any, fields: Sequence[str]) -> str:
    parts: list[object] = []
    for name in fields:
        value = getattr(record, name)
        parts.extend(value if isinstance(value, tuple) else (value,))
    return " ".join([_TAG_OF[type(record)], *map(_text, parts)])


def format_pyfg(graph: PyfgGraph) -> str:
    """A graph as PyFG text, in PyFactorGraph's order (poses first: its reader tells 2D from the first line).

    Args:
        graph: The graph.

    Returns:
        The text, one line per record, each ending in a newline.
    """
    lines: list[str] = []
    for name in _FIELD_OF.values():
        for record in getattr(graph, name):
            lines.append(_line(record, record.__dataclass_fields__))
    return "".join(line + "\n" for line in lines)


def write_pyfg(path: str | Path, graph: PyfgGraph) -> Path:
    """Write a graph as a PyFG file, atomically (:func:`coopnav.io.atomic.atomic_write_text`).

    Args:
        path: The destination.
        graph: The graph.

    Returns:
        The path written.

    Raises:
        OutputError: If it cannot be written.
    """
    return atomic_write_text(path, format_pyfg(graph))

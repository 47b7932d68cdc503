"""Rows of results (``dict``s with the same keys) rendered as text, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np

Row = Mapping[str, object]
Format = Literal["table", "json", "csv"]


def _cell(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e-3 and value != 0.0 else f"{value:.3f}"
    return str(value)


def format_table(rows: Sequence[Row]) -> str:
    """Render rows as an aligned plain-text table.

    Args:
        rows: The rows; the first row's keys are the columns.

    Returns:
        The table, one line per row after a header line.
    """
    if not rows:
        return "(no rows)\n"
    cols = list(rows[0])
    cells = [[_cell(r[c]) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(cols, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join(lines) + "\n"


def format_csv(rows: Sequence[Row]) -> str:
    """Render rows as CSV with a header line (full float precision).

    Args:
        rows: The rows.

    Returns:
        The CSV text.
    """
    buf = io.StringIO()
    if rows:
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return buf.getvalue()


def format_csv_columns(columns: Mapping[str, Sequence[object] | np.ndarray]) -> str:
    """Render equal-length columns as CSV: :func:`format_csv` of their rows, byte for byte, in one pass.

    A long log's tracks are columns already: turning them into a dict per row cost
    more than the writing (a 15-minute 10 Hz track: 0.4 s, this ~20 times less).
    Arrays are written through ``tolist()``, whose Python floats print as numpy's do.

    Args:
        columns: Column name -> values, every column as long.

    Returns:
        The CSV text (empty, like :func:`format_csv` of no rows, for no columns or empty ones).

    Raises:
        ValueError: If the columns differ in length.
    """
    values = [c.tolist() if isinstance(c, np.ndarray) else list(c) for c in columns.values()]
    if not values or not any(values):
        return ""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(list(columns))
    writer.writerows(zip(*values, strict=True))
    return buf.getvalue()


def format_json(data: object) -> str:
    """Render data as indented JSON.

    Args:
        data: JSON-serialisable data.

    Returns:
        The JSON text with a final newline.
    """
    return json.dumps(data, indent=2) + "\n"


def render(rows: Sequence[Row] | Row, fmt: Format) -> str:
    """Render one row or a list of rows in the given format.

    Args:
        rows: One row (rendered as a single object in JSON) or several.
        fmt: ``"table"``, ``"json"`` or ``"csv"``.

    Returns:
        The text.
    """
    if fmt == "json":
        return format_json(dict(rows) if isinstance(rows, Mapping) else [dict(r) for r in rows])
    many = [rows] if isinstance(rows, Mapping) else list(rows)
    return format_table(many) if fmt == "table" else format_csv(many)

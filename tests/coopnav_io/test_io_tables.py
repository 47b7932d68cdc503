"""coopnav.io.tables: rows rendered as an aligned table, CSV or JSON."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.io.tables import Row, format_csv, format_csv_columns, format_json, format_table, render

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)
FINITE = st.floats(allow_nan=False, allow_infinity=False)

ROWS: list[Row] = [
    {"x": 0.0, "residual_mean_m": 5.615136155495367, "n_runs": 49, "name": "a"},
    {"x": 500.0, "residual_mean_m": 0.0001234, "n_runs": 7, "name": "longer name"},
    {"x": 12345.678, "residual_mean_m": -2.5, "n_runs": 1000, "name": "b"},
]


def read_csv(text: str) -> list[dict[str, str]]:
    """Parse CSV text with a header line."""
    return list(csv.DictReader(io.StringIO(text)))


# --- format_table --------------------------------------------------------------------------------


def test_table_has_a_header_and_one_line_per_row() -> None:
    lines = format_table(ROWS).rstrip("\n").split("\n")
    assert len(lines) == 1 + len(ROWS)
    assert lines[0].split() == ["x", "residual_mean_m", "n_runs", "name"]
    assert format_table(ROWS).endswith("\n")


def test_table_columns_are_right_aligned() -> None:
    lines = format_table(ROWS).rstrip("\n").split("\n")
    assert len({len(line) for line in lines}) == 1
    # every column ends at the same character offset in every line
    header = lines[0]
    ends = [header.index(col) + len(col) for col in ("x", "residual_mean_m", "n_runs", "name")]
    for line in lines:
        for end in ends:
            assert line[end - 1] != " "
            assert end == len(line) or line[end] == " "


def test_table_formats_floats_compactly() -> None:
    lines = format_table(ROWS).rstrip("\n").split("\n")
    assert lines[1].split()[:3] == ["0.000", "5.615", "49"]
    assert lines[2].split()[:3] == ["500.000", "0.0001234", "7"]
    assert lines[3].split()[:3] == ["12345.678", "-2.500", "1000"]


def test_table_of_no_rows() -> None:
    assert format_table([]) == "(no rows)\n"


def test_table_with_a_long_value_widens_its_column() -> None:
    text = format_table([{"a": "x" * 30, "b": 1}, {"a": "y", "b": 2}])
    lines = text.rstrip("\n").split("\n")
    assert {len(line) for line in lines} == {30 + 2 + 1}


# --- format_csv ----------------------------------------------------------------------------------


def test_csv_round_trips_with_full_float_precision() -> None:
    values = [0.1 + 0.2, 1.0 / 3.0, 1e-300, 123456789.12345679, -0.0, 5e-324, 1.7976931348623157e308]
    rows: list[Row] = [{"i": i, "v": v} for i, v in enumerate(values)]
    parsed = read_csv(format_csv(rows))
    assert [r["v"] for r in parsed] == [repr(v) for v in values]
    assert [float(r["v"]) for r in parsed] == values
    assert [int(r["i"]) for r in parsed] == list(range(len(values)))


@SETTINGS
@given(st.lists(st.tuples(FINITE, FINITE), min_size=1, max_size=10))
def test_csv_round_trip_is_repr_exact(pairs: list[tuple[float, float]]) -> None:
    rows: list[Row] = [{"a": a, "b": b} for a, b in pairs]
    parsed = read_csv(format_csv(rows))
    assert [(r["a"], r["b"]) for r in parsed] == [(repr(a), repr(b)) for a, b in pairs]
    assert [(float(r["a"]), float(r["b"])) for r in parsed] == pairs


def test_csv_header_line_and_quoting() -> None:
    text = format_csv([{"name": 'a, "quoted"\nvalue', "n": 1}])
    assert text.startswith("name,n\n")
    assert read_csv(text) == [{"name": 'a, "quoted"\nvalue', "n": "1"}]


def test_csv_of_no_rows_is_empty() -> None:
    assert format_csv([]) == ""


# --- format_json / render ------------------------------------------------------------------------


def test_render_dict_as_json_is_an_object() -> None:
    row = ROWS[0]
    data = json.loads(render(row, "json"))
    assert data == dict(row)


def test_render_list_as_json_is_a_list() -> None:
    data = json.loads(render(ROWS, "json"))
    assert isinstance(data, list)
    assert data == [dict(r) for r in ROWS]


def test_render_json_keeps_full_precision_and_ends_with_newline() -> None:
    text = render([{"v": 1.0 / 3.0}], "json")
    assert text.endswith("\n")
    assert json.loads(text)[0]["v"] == 1.0 / 3.0


def test_render_one_row_as_table_and_csv() -> None:
    row = ROWS[1]
    assert render(row, "table") == format_table([row])
    assert render(row, "csv") == format_csv([row])
    assert len(read_csv(render(row, "csv"))) == 1


def test_render_many_rows_as_table_and_csv() -> None:
    assert render(ROWS, "table") == format_table(ROWS)
    assert render(ROWS, "csv") == format_csv(ROWS)
    assert render(tuple(ROWS), "csv") == format_csv(ROWS)


def test_format_json_is_indented() -> None:
    text = format_json({"a": [1, 2]})
    assert "\n  " in text
    assert json.loads(text) == {"a": [1, 2]}


def test_table_shows_non_finite_values() -> None:
    lines = format_table([{"a": math.inf, "b": math.nan}]).rstrip("\n").split("\n")
    assert lines[1].split() == ["inf", "nan"]


# --- format_csv_columns --------------------------------------------------------------------------


def test_columns_are_the_rows_csv_byte_for_byte() -> None:
    rng = np.random.default_rng(7)
    # Every magnitude float64 prints in, where repr switches between positional and scientific.
    x = rng.standard_normal(2000) * 10.0 ** rng.integers(-30, 30, 2000)
    edge = np.array([0.0, -0.0, math.nan, math.inf, -math.inf, 1e16, 1e-4, 9.999999999999999e-05, 5e-324])
    t = np.concatenate([x, edge])
    names = [f"n{i}" for i in range(t.size)]
    columns: dict[str, list[str] | np.ndarray] = {"t": t, "scaled": t * 3.0, "name": names}
    rows: list[Row] = [{"t": a, "scaled": b, "name": c} for a, b, c in zip(t, t * 3.0, names, strict=True)]
    assert format_csv_columns(columns) == format_csv(rows)


def test_columns_of_no_rows_are_empty_and_uneven_ones_refused() -> None:
    assert format_csv_columns({}) == format_csv([]) == ""
    assert format_csv_columns({"a": np.zeros(0)}) == ""
    with pytest.raises(ValueError, match="shorter than argument 1"):
        format_csv_columns({"a": [1.0, 2.0], "b": [1.0]})

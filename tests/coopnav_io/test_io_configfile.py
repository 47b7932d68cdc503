"""coopnav.io.configfile: TOML tables into validated config dataclasses, errors with key paths."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pytest

from coopnav.errors import ConfigError
from coopnav.io.configfile import from_mapping, load_toml


@dataclass(frozen=True, slots=True)
class Inner:
    x: float = 1.0
    n: int = 2

    def __post_init__(self) -> None:
        if self.x < 0.0:
            raise ConfigError(f"x={self.x!r} must be >= 0")


@dataclass(frozen=True, slots=True)
class Root:
    name: str
    inner: Inner = field(default_factory=Inner)
    opt: Inner | None = None
    maybe: float | None = None
    mode: Literal["a", "b"] = "a"
    level: Literal[1, 2] = 1
    xs: tuple[float, ...] = ()
    pair: tuple[float, int] = (0.0, 0)
    grid: tuple[tuple[float, float], ...] = ()
    flag: bool = False
    items: tuple[Inner, ...] = ()


@dataclass(frozen=True, slots=True)
class Middle:
    inner: Inner
    label: str = ""


@dataclass(frozen=True, slots=True)
class Outer:
    middle: Middle
    scale: float = 1.0

    def __post_init__(self) -> None:
        if self.scale > 10.0:
            raise ConfigError(f"scale={self.scale!r} is too large; give <= 10")


@dataclass(frozen=True, slots=True)
class Unsupported:
    things: list[int]


def build(data: dict[str, Any]) -> Root:
    return from_mapping(Root, data, "root")


def message(data: object, cls: type[Any] = Root, where: str = "root") -> str:
    with pytest.raises(ConfigError) as info:
        from_mapping(cls, data, where)
    return str(info.value)


# --- what is accepted -------------------------------------------------------------------------


def test_defaults_fill_what_the_table_leaves_out() -> None:
    assert build({"name": "r"}) == Root(name="r")


def test_an_integer_is_accepted_for_a_float_and_becomes_a_float() -> None:
    root = build({"name": "r", "inner": {"x": 3}, "maybe": 4, "xs": [1, 2.5]})
    assert root.inner.x == 3.0
    assert type(root.inner.x) is float
    assert root.maybe == 4.0
    assert type(root.maybe) is float
    assert root.xs == (1.0, 2.5)
    assert all(type(v) is float for v in root.xs)


def test_arrays_become_tuples() -> None:
    root = build({"name": "r", "xs": [1.5, -2.0, 3.25], "pair": [1, 7], "grid": [[1, 2], [3.5, -4]]})
    assert root.xs == (1.5, -2.0, 3.25)
    assert root.pair == (1.0, 7)
    assert type(root.pair[0]) is float
    assert type(root.pair[1]) is int
    assert root.grid == ((1.0, 2.0), (3.5, -4.0))
    assert isinstance(root.grid, tuple)
    assert all(isinstance(p, tuple) for p in root.grid)
    assert build({"name": "r", "xs": []}).xs == ()


def test_nested_and_optional_tables() -> None:
    root = build({"name": "r", "inner": {"x": 0.5}, "opt": {"n": 7}, "items": [{"x": 1.0}, {"n": 3}]})
    assert root.inner == Inner(x=0.5)
    assert root.opt == Inner(n=7)
    assert root.items == (Inner(x=1.0), Inner(n=3))
    assert build({"name": "r"}).opt is None
    deep = from_mapping(Outer, {"middle": {"inner": {"x": 2}}}, "outer")
    assert deep == Outer(Middle(Inner(x=2.0)))


def test_literal_choices_and_bools() -> None:
    root = build({"name": "r", "mode": "b", "level": 2, "flag": True})
    assert (root.mode, root.level, root.flag) == ("b", 2, True)


# --- what is refused --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"name": "r", "inner": {"x": True}}, "root.inner.x=True must be a number"),
        ({"name": "r", "inner": {"x": False}}, "root.inner.x=False must be a number"),
        ({"name": "r", "inner": {"n": True}}, "root.inner.n=True must be an integer"),
        ({"name": "r", "maybe": True}, "root.maybe=True must be a number"),
        ({"name": "r", "xs": [1.0, True]}, "root.xs[1]=True must be a number"),
        ({"name": "r", "pair": [1.0, False]}, "root.pair[1]=False must be an integer"),
    ],
)
def test_a_bool_is_not_a_number(data: dict[str, Any], expected: str) -> None:
    assert message(data) == expected


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"name": "r", "inner": {"x": "1.0"}}, "root.inner.x='1.0' must be a number"),
        ({"name": "r", "inner": {"x": [1.0]}}, "root.inner.x=[1.0] must be a number"),
        ({"name": "r", "inner": {"n": 2.0}}, "root.inner.n=2.0 must be an integer"),
        ({"name": "r", "inner": {"n": 2.5}}, "root.inner.n=2.5 must be an integer"),
        ({"name": 3}, "root.name=3 must be a str"),
        ({"name": "r", "flag": 1}, "root.flag=1 must be a bool"),
        ({"name": "r", "flag": "true"}, "root.flag='true' must be a bool"),
        ({"name": "r", "xs": "1, 2"}, "root.xs='1, 2' must be an array"),
        ({"name": "r", "xs": {"a": 1}}, "root.xs={'a': 1} must be an array"),
        ({"name": "r", "pair": [1.0]}, "root.pair=[1.0] must have 2 elements"),
        ({"name": "r", "pair": [1.0, 2, 3]}, "root.pair=[1.0, 2, 3] must have 2 elements"),
        ({"name": "r", "grid": [[1.0, 2.0], [3.0]]}, "root.grid[1]=[3.0] must have 2 elements"),
        ({"name": "r", "grid": [[1.0, 2.0], [3.0, "x"]]}, "root.grid[1][1]='x' must be a number"),
        ({"name": "r", "inner": 5}, "root.inner must be a table of keys, got int 5"),
        ({"name": "r", "inner": [1]}, "root.inner must be a table of keys, got list [1]"),
        ({"name": "r", "opt": "none"}, "root.opt must be a table of keys, got str 'none'"),
        ({"name": "r", "items": [{"x": 1.0}, 2]}, "root.items[1] must be a table of keys, got int 2"),
    ],
)
def test_a_wrong_type_is_named_with_its_path(data: dict[str, Any], expected: str) -> None:
    assert message(data) == expected


def test_the_top_level_must_be_a_table() -> None:
    assert message([1, 2]) == "root must be a table of keys, got list [1, 2]"
    assert message("x", where="file.toml") == "file.toml must be a table of keys, got str 'x'"


def test_a_literal_must_be_one_of_the_choices() -> None:
    assert message({"name": "r", "mode": "c"}) == "root.mode='c': choose one of 'a', 'b'"
    assert message({"name": "r", "mode": "A"}) == "root.mode='A': choose one of 'a', 'b'"
    assert message({"name": "r", "level": 3}) == "root.level=3: choose one of 1, 2"


def test_a_bool_is_not_an_integer_choice() -> None:
    # True == 1 in Python, but a TOML `true` is not the number 1.
    assert message({"name": "r", "level": True}) == "root.level=True: choose one of 1, 2"


def test_a_missing_required_key_is_named() -> None:
    assert message({}) == "root: missing key 'name'"
    assert message({"middle": {}}, Outer, "outer") == "outer.middle: missing key 'inner'"


def test_an_unknown_key_lists_the_allowed_keys() -> None:
    assert message({"name": "r", "colour": "red"}) == (
        "root: unknown key 'colour'; allowed keys: flag, grid, inner, items, level, maybe, mode, name, opt, pair, xs"
    )
    assert message({"name": "r", "inner": {"y": 1.0}}) == "root.inner: unknown key 'y'; allowed keys: n, x"


def test_several_unknown_keys_name_the_first_in_order() -> None:
    assert message({"name": "r", "zz": 1, "aa": 2}).startswith("root: unknown key 'aa'")


def test_nested_error_paths() -> None:
    assert message({"middle": {"inner": {"x": "big"}}}, Outer, "outer") == "outer.middle.inner.x='big' must be a number"
    assert message({"middle": {"inner": {"q": 1}}}, Outer, "outer") == (
        "outer.middle.inner: unknown key 'q'; allowed keys: n, x"
    )
    assert message({"name": "r", "items": [{"x": 1.0}, {"y": 1.0}]}) == (
        "root.items[1]: unknown key 'y'; allowed keys: n, x"
    )


def test_a_value_the_dataclass_rejects_gets_the_table_path() -> None:
    assert message({"name": "r", "inner": {"x": -1}}) == "root.inner: x=-1.0 must be >= 0"
    assert message({"name": "r", "opt": {"x": -2.5}}) == "root.opt: x=-2.5 must be >= 0"
    assert message({"name": "r", "items": [{"x": 1.0}, {"x": -3.0}]}) == "root.items[1]: x=-3.0 must be >= 0"
    assert message({"middle": {"inner": {"x": -1.0}}}, Outer, "outer") == "outer.middle.inner: x=-1.0 must be >= 0"
    # the outermost table's own check is prefixed once, not once per level
    assert message({"middle": {"inner": {}}, "scale": 11}, Outer, "outer") == (
        "outer: scale=11.0 is too large; give <= 10"
    )


def test_an_unsupported_field_type_is_a_programming_error() -> None:
    with pytest.raises(TypeError, match="no TOML conversion"):
        from_mapping(Unsupported, {"things": [1]}, "u")


# --- load_toml --------------------------------------------------------------------------------


def test_load_toml_reads_a_file_into_plain_types(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text('name = "r"\nxs = [1, 2.5]\n[inner]\nx = 2\n', encoding="utf-8")
    data = load_toml(path)
    assert data == {"name": "r", "xs": [1, 2.5], "inner": {"x": 2}}
    assert from_mapping(Root, data, path.name) == Root(name="r", xs=(1.0, 2.5), inner=Inner(x=2.0))


def test_load_toml_names_the_file_of_invalid_toml(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text('name = "r"\nx = = 1\n', encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_toml(path)
    assert str(info.value).startswith(f"{path} is not valid TOML")
    assert "line 2" in str(info.value)


def test_load_toml_names_a_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(ConfigError) as info:
        load_toml(path)
    assert str(info.value) == f"cannot read {path}: No such file or directory; check the path"


def test_load_toml_refuses_a_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_toml(tmp_path)

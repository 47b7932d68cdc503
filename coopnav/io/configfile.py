"""Configuration files (TOML) turned into validated config dataclasses.

The dataclasses validate their own values in ``__post_init__``; this module
checks what only the file can get wrong (unknown keys, wrong types, tables
where numbers belong) and puts the key's path in front of every message, so a
user reads ``vehicle[1].nav_error: compass_bias_deg=200.0 deg is outside
[-180, 180]`` and knows where to look.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from coopnav.errors import ConfigError
from coopnav.io.inputs import read_input_text
from coopnav.io.parsing import MAX_CHARS, parse_toml

T = TypeVar("T")
#: The largest configuration file read (bytes): as large as the parser takes, UTF-8 being at
#: least a byte a character (see :data:`coopnav.io.parsing.MAX_CHARS`).
MAX_CONFIG_BYTES = MAX_CHARS


def load_toml(path: str | Path, what: str = "") -> dict[str, Any]:
    """Read a TOML file, through coopnav's one door for inputs and its one parser.

    Args:
        path: The file.
        what: What the file is, for messages (e.g. ``"mission file"``).

    Returns:
        Its top-level table.

    Raises:
        ConfigError: If the path is not a readable regular file (checked before
            opening, so a FIFO is refused, not waited on), the file is larger than
            :data:`MAX_CONFIG_BYTES` or not UTF-8, or the text is not valid TOML
            (see :func:`coopnav.io.parsing.parse_toml`).
    """
    p = Path(path)
    text = read_input_text(p, what, ConfigError, MAX_CONFIG_BYTES)
    return parse_toml(text, f"{what} {p}" if what else str(p))


def from_mapping(cls: type[T], data: object, where: str, internal: Mapping[str, Any] | None = None) -> T:
    """Build config dataclass ``cls`` from a TOML table.

    Args:
        cls: A dataclass whose fields are floats, ints, strings, bools,
            ``Literal`` choices, tuples, optional values or nested dataclasses.
        data: The table.
        where: The table's path in the file, for messages (e.g. ``"vehicle[1]"``).
        internal: Values of fields the program sets itself (not keys a file may use).

    Returns:
        The instance.

    Raises:
        ConfigError: Naming the key for an unknown key, a wrong type, a missing
            required key, or a value the dataclass rejects.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a table of keys, got {type(data).__name__} {data!r}")
    extra = dict(internal or {})
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name not in extra}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(sorted(fields))}")
    missing = [n for n, f in fields.items() if _required(f) and n not in data]
    if missing:
        raise ConfigError(f"{where}: missing key {missing[0]!r}")
    hints = typing.get_type_hints(cls)
    kwargs = {name: _convert(hints[name], value, f"{where}.{name}") for name, value in data.items()} | extra
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _required(f: dataclasses.Field[Any]) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def _scalar(tp: type[Any], value: Any, where: str) -> Any:
    if tp is float or tp is int:
        # TOML integers are numbers too, but a bool is not one.
        ok = isinstance(value, int | float) if tp is float else isinstance(value, int)
        if isinstance(value, bool) or not ok:
            raise ConfigError(f"{where}={value!r} must be {'a number' if tp is float else 'an integer'}")
        try:
            return tp(value)
        except OverflowError:  # tomllib reads integers of any size
            bits = value.bit_length()
            raise ConfigError(f"{where} is an integer of {bits} bits, beyond any float; give a number") from None
    if not isinstance(value, tp):
        raise ConfigError(f"{where}={value!r} must be a {tp.__name__}")
    return value


def _union(args: tuple[Any, ...], value: Any, where: str) -> Any:
    if value is None and type(None) in args:
        return None  # JSON's null (TOML has none)
    first: ConfigError | None = None
    for option in (a for a in args if a is not type(None)):
        try:
            return _convert(option, value, where)
        except ConfigError as exc:
            first = first or exc
    assert first is not None
    raise first


def _tuple(args: tuple[Any, ...], value: Any, where: str) -> tuple[Any, ...]:
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{where}={value!r} must be an array")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        raise ConfigError(f"{where}={value!r} must have {len(args)} elements")
    return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))


def _convert(tp: Any, value: Any, where: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp in (float, int, str, bool):
        return _scalar(tp, value, where)
    if origin is typing.Literal:
        # A bool equals 1 and 0, yet is no integer choice: match the type too.
        if not any(value == a and type(value) is type(a) for a in args):
            raise ConfigError(f"{where}={value!r}: choose one of {', '.join(map(repr, args))}")
        return value
    if origin in (typing.Union, types.UnionType):
        return _union(args, value, where)
    if origin is tuple:
        return _tuple(args, value, where)
    if origin in (Mapping, dict):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}={value!r} must be a table")
        return {_scalar(str, k, f"{where} key"): _convert(args[1], v, f"{where}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp):
        return from_mapping(tp, value, where)  # type: ignore[arg-type]
    raise TypeError(f"{where}: no TOML conversion for field type {tp!r}")  # a programming error, not a user's


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string (what every writer of a file coopnav reads back uses).

    A JSON string is a TOML basic string, except that TOML also forbids a raw DEL.
    """
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")

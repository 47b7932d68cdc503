"""The one place TOML and JSON text is parsed, with limits a hostile file cannot get past.

``tomllib`` and ``json`` recurse once per nesting level, so ``a = [[[[...]]]]``
100 000 deep raises ``RecursionError`` (a traceback, not a message). Here the
depth is measured first by a scan that cannot overflow the stack: it steps
over strings (and TOML comments) token by token and counts only the brackets
outside them, and the parts of TOML's dotted keys (``a.b.c``), which nest
without brackets and cost tomllib the square of their length. The size is
bounded as well (:data:`MAX_CHARS`), and an integer with more digits than
Python converts (see :func:`sys.get_int_max_str_digits`), which the parsers
report with a bare ``ValueError``, becomes a one-line message naming where.
Text arrives decoded (bytes that are not UTF-8 are named, line and column, by
:func:`coopnav.io.inputs.decode_text`); a leading byte-order mark is dropped
here too, as it is no content.
"""

from __future__ import annotations

import json
import re
import string
import sys
import tomllib
from collections.abc import Mapping
from typing import Any

from coopnav.errors import ConfigError, CoopnavError, LogFormatError

#: The deepest structure coopnav writes: a JSONL header's metadata (the simulator's
#: scenario: vehicle -> ftl -> estimator_config -> ... ) nests 8 levels, a scenario
#: TOML 6. Eight times that is generous headroom yet far below the interpreter's
#: recursion limit (1000 frames), which the parsers use a few of per level.
MAX_DEPTH = 64
#: The longest TOML or JSON document accepted (characters). The configs coopnav
#: writes are a few kB, a mission file takes about 60 bytes a waypoint (so this
#: holds some 70 000 of them), and a JSONL line holds one record (~200 bytes) or
#: the header (8 kB for the 8-vehicle fleet scenario). The scan and the parser
#: together take about 1.5 s a MiB of hostile text, so the worst is seconds.
MAX_CHARS = 4 * 2**20
BOM = "\ufeff"
_OPENERS = frozenset("[{")
_CLOSERS = frozenset("]}")
# A string (an unterminated one runs to the end) or a bracket; everything else is skipped.
_JSON_TOKENS = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?|[\[\]{}]', re.DOTALL)
# A string or comment (stepped over whole), a bare key or number, or any other single
# character but a blank: a bracket, a dot, '=', ',' or a newline.
_TOML_TOKENS = re.compile(
    r"'''.*?(?:'''|\Z)"  # multi-line literal string
    r'|"""(?:\\.|[^\\])*?(?:"""|\Z)'  # multi-line basic string
    r'|"[^"\\\n]*(?:\\.[^"\\\n]*)*"?'  # basic string
    r"|'[^'\n]*'?"  # literal string
    r"|#[^\n]*"  # comment
    r"|[A-Za-z0-9_-]+"  # bare key, or a number's digits
    r"|[^ \t]",
    re.DOTALL,
)
_KEY_PART_START = frozenset("\"'#_-" + string.ascii_letters + string.digits)


def _line_of(text: str, index: int) -> int:
    return text.count("\n", 0, index) + 1


def _check_size(text: str, where: str, kind: str, error: type[CoopnavError]) -> None:
    if len(text) > MAX_CHARS:
        raise error(
            f"{where}: {len(text)} characters of {kind}, more than the {MAX_CHARS} accepted; is it the right file?"
        )


def _scan_json(text: str, where: str, error: type[CoopnavError]) -> None:
    """Refuse brackets nested deeper than :data:`MAX_DEPTH`, without recursing."""
    if text.count("[") + text.count("{") <= MAX_DEPTH:
        return  # too few brackets to nest that deep: the common case, for two C-speed counts
    depth = 0
    for match in _JSON_TOKENS.finditer(text):
        token = match.group()
        if token in _OPENERS:
            depth += 1
            if depth > MAX_DEPTH:
                raise error(_too_deep(where, 1))
        elif token in _CLOSERS:
            depth = max(depth - 1, 0)


def _scan_toml(text: str, where: str, error: type[CoopnavError]) -> None:
    """Refuse brackets nested, or a dotted key (``a.b.c``) made, deeper than :data:`MAX_DEPTH`.

    tomllib's time and memory grow with the square of a dotted key's length
    (3000 parts: 0.4 s and 50 MB; 100 000 exhaust the machine), so long keys
    are refused before it sees them.
    """
    if text.count("[") + text.count("{") <= MAX_DEPTH and text.count(".") <= MAX_DEPTH:
        return  # the common case, for three C-speed counts
    depth = dots = 0
    for match in _TOML_TOKENS.finditer(text):
        token = match.group()
        if token == ".":
            dots += 1  # a float's point counts too, but a value never has two in a row
            if dots > MAX_DEPTH:
                raise error(_too_deep(where, _line_of(text, match.start())))
        elif token[0] not in _KEY_PART_START:  # a comment, a string or a bare word may sit between dots
            dots = 0
            if token in _OPENERS:
                depth += 1
                if depth > MAX_DEPTH:
                    raise error(_too_deep(where, _line_of(text, match.start())))
            elif token in _CLOSERS:
                depth = max(depth - 1, 0)


def _too_deep(where: str, line: int) -> str:
    at = f" (line {line})" if line > 1 else ""
    return (
        f"{where}: nested more than {MAX_DEPTH} levels deep{at}; no coopnav file nests that deep, "
        "so it is damaged or not meant for coopnav"
    )


def _too_deep_data(data: object) -> bool:
    """Whether tables and arrays nest deeper than :data:`MAX_DEPTH` (TOML's dotted keys nest without brackets)."""
    stack: list[tuple[object, int]] = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            return True
        if isinstance(node, Mapping):
            stack += [(v, depth + 1) for v in node.values()]
        elif isinstance(node, list):
            stack += [(v, depth + 1) for v in node]
    return False


def _big_integer(text: str, where: str, error: type[CoopnavError]) -> CoopnavError | None:
    """The error for an integer too long to convert, if that is what failed; else ``None``."""
    limit = sys.get_int_max_str_digits()
    if limit == 0:  # no limit set, so no integer failed for its length
        return None
    match = re.search(rf"\d{{{limit + 1},}}", text)
    if match is None:
        return None
    at = f" (line {_line_of(text, match.start())})" if "\n" in text else ""
    return error(
        f"{where}: a number of {len(match.group())} digits{at}, more than the {limit} coopnav reads; "
        "it is damaged, or write it as a float"
    )


def parse_json(text: str, where: str, error: type[CoopnavError] = LogFormatError, source: str = "file") -> Any:
    """Parse one JSON document.

    Args:
        text: The text (a leading byte-order mark is dropped).
        where: Where it is, for messages (``file:line`` for a JSONL line).
        error: The error class to raise.
        source: What holds the text, for messages ("the log is corrupt or truncated").

    Returns:
        The value.

    Raises:
        CoopnavError: ``error``, if the text is too long, nested too deep, not JSON,
            or holds an integer too long to convert.
    """
    text = text.removeprefix(BOM)
    _check_size(text, where, "JSON", error)
    _scan_json(text, where, error)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{where}: not JSON ({exc.msg}); the {source} is corrupt or truncated") from None
    except ValueError as exc:
        raise _big_integer(text, where, error) or error(f"{where}: not JSON ({exc})") from None


def parse_toml(text: str, where: str, error: type[CoopnavError] = ConfigError) -> dict[str, Any]:
    """Parse one TOML document.

    Args:
        text: The text (a leading byte-order mark is dropped).
        where: What it is, for messages (e.g. ``"topic map maps/lab.toml"``).
        error: The error class to raise.

    Returns:
        Its top-level table.

    Raises:
        CoopnavError: ``error``, if the text is too long, nested too deep, not
            TOML (tomllib's message folded onto one line), or holds an integer
            too long to convert.
    """
    text = text.removeprefix(BOM)
    _check_size(text, where, "TOML", error)
    _scan_toml(text, where, error)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = " ".join(str(exc).split())  # the CLI prints errors on one line
        raise error(f"{where} is not valid TOML: {message}") from None
    except ValueError as exc:
        raise _big_integer(text, where, error) or error(f"{where} is not valid TOML: {exc}") from None
    if _too_deep_data(data):
        raise error(_too_deep(where, 1))
    return data

"""Jobs for tests/coopnav/test_parallel.py, in a module of their own so workers import it quickly."""

from __future__ import annotations

import time

from coopnav.errors import ConfigError


def slow_echo(item: tuple[int, float]) -> int:
    """Return the index after sleeping: with falling delays, later items finish first."""
    index, delay = item
    time.sleep(delay)
    return index


def fail_on_two(x: int) -> int:
    """A job that rejects one item the way coopnav does."""
    if x == 2:
        raise ConfigError("item 2 is bad")
    return x

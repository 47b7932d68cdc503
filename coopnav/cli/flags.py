"""Argument types shared by the commands: a flag's value checked by :mod:`coopnav.validate` at parse time."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.limits import Limit


def positive_amount(flag: str, unit: str, noun: str, limit: Limit) -> Callable[[str], float]:
    """An argparse ``type`` for a number > 0 and at most ``limit``, refused in the shared wording.

    Args:
        flag: The option, e.g. ``"--duration"``.
        unit: Its unit symbol, e.g. ``"s"``.
        noun: What the number counts, for the not-a-number message, e.g. ``"seconds"``.
        limit: The largest value (one of :mod:`coopnav.limits`).

    Returns:
        The parser of the option's text.
    """

    def parse(text: str) -> float:
        try:
            return validate.positive(flag, float(text), unit, limit)
        except ConfigError as exc:  # it names the value and the limit
            raise argparse.ArgumentTypeError(str(exc)) from None
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{flag}={text!r} must be a number of {noun} > 0") from exc

    return parse

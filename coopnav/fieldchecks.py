"""Cheap checks of a record's fields, raising :class:`~coopnav.errors.MessageError` naming the field.

Records (:mod:`coopnav.messages`) are made once per message read, so each check
keeps the common case (a finite plain float, a plain string) to one or two
comparisons and builds a message only for a suspect value.
"""

from __future__ import annotations

import math
import reprlib
import sys

import numpy as np

from coopnav.errors import MessageError

#: What a numeric field accepts: Python and NumPy reals (a bool is refused apart).
_REAL = (int, float, np.integer, np.floating)


def finite(record: str, **fields: float) -> None:
    """Each field is a finite number (a NumPy real or an int too, never a bool).

    Args:
        record: The record's type name, for the message.
        **fields: Field name to value.

    Raises:
        MessageError: Naming the first field that is not a finite number.
    """
    for name, value in fields.items():
        # The common case (a finite plain float: x - x is 0 for those alone, NaN for inf
        # and NaN) costs one comparison.
        if type(value) is not float or value - value != 0.0:
            _number(record, name, value)


def _number(record: str, name: str, value: object) -> None:
    """Check one value that is not a finite plain float: a NumPy real or an int may still be one."""
    if isinstance(value, bool) or not isinstance(value, _REAL):
        raise MessageError(f"{record}.{name}={shown(value)} has type {type(value).__name__}; give a number")
    try:
        ok = math.isfinite(value)
    except OverflowError:  # an int too large for a float; too long to print, too
        raise MessageError(
            f"{record}.{name} is an integer of {int(value).bit_length()} bits, too large for a float; give a number"
        ) from None
    if not ok:
        raise MessageError(f"{record}.{name}={value!r} is not finite; drop or repair the message")


def is_real(value: object) -> bool:
    """Whether ``value`` is a number a float64 holds (NaN and inf included: finiteness is checked apart).

    Args:
        value: Anything.

    Returns:
        ``True`` for a float, a NumPy real or an int within float range; ``False`` for a bool or anything else.
    """
    if type(value) is float:
        return True
    if isinstance(value, bool) or not isinstance(value, _REAL):
        return False
    return not isinstance(value, int) or abs(value) <= sys.float_info.max


def shown(value: object) -> str:
    """A wrong value for a message: its start only, on one line (it may be a megabyte string).

    Args:
        value: Anything.

    Returns:
        Its shortened ``repr``.
    """
    return reprlib.repr(value)


def non_negative(record: str, **fields: float) -> None:
    """Each field (already checked finite) is >= 0.

    Args:
        record: The record's type name, for the message.
        **fields: Field name to value.

    Raises:
        MessageError: Naming the first negative field.
    """
    for name, value in fields.items():
        if value < 0.0:
            raise MessageError(f"{record}.{name}={value!r} is negative; it must be >= 0")


def vehicle(record: str, field: str, value: str) -> None:
    """A vehicle's name: a non-empty string.

    Args:
        record: The record's type name, for the message.
        field: The field's name.
        value: Its value.

    Raises:
        MessageError: If it is not a string or is empty.
    """
    if type(value) is not str and not isinstance(value, str):
        raise MessageError(f"{record}.{field}={shown(value)} has type {type(value).__name__}; give the vehicle's name")
    if not value:
        raise MessageError(f"{record}.{field} is empty; name the vehicle (e.g. 'lv', 'fv')")


def text(record: str, **fields: str) -> None:
    """Each field is a string (which may be empty).

    Args:
        record: The record's type name, for the message.
        **fields: Field name to value.

    Raises:
        MessageError: Naming the first field that is not a string.
    """
    for name, value in fields.items():
        if type(value) is not str and not isinstance(value, str):
            raise MessageError(f"{record}.{name}={shown(value)} has type {type(value).__name__}; give a string")


def parts(record: str, name: str, value: object, names: tuple[str, ...]) -> None:
    """A fixed-length tuple of finite numbers (a waypoint, a flattened covariance).

    Args:
        record: The record's type name, for the message.
        name: The field's name.
        value: Its value.
        names: Each part's suffix to the field's name in a message (e.g. ``".north"``).

    Raises:
        MessageError: If it is not a tuple of that length, or a part is not a finite number.
    """
    if not isinstance(value, tuple | list) or len(value) != len(names):
        raise MessageError(f"{record}.{name}={shown(value)} must be a tuple of {len(names)} numbers")
    for part, v in zip(names, value, strict=True):
        if type(v) is not float or v - v != 0.0:  # as in finite: a name is made only for a suspect value
            _number(record, name + part, v)

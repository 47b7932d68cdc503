"""Value checks shared by every config dataclass and CLI option.

Each check names the value the way the caller's user knows it (a dataclass
field or a CLI option) and says what is allowed, in one line.
"""

from __future__ import annotations

import math

from coopnav.errors import ConfigError
from coopnav.limits import Limit

#: Values up to this magnitude are shown in full in messages; longer ones as ``1e+30``.
_SHOWN_IN_FULL = 1e15


def finite(name: str, value: float, unit: str = "") -> float:
    """Require a finite number.

    Args:
        name: The field or option name.
        value: The value.
        unit: Unit shown after the value in the message.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is NaN or infinite.
    """
    try:
        v = float(value)
    except OverflowError:  # an integer beyond any float, too long to print
        raise ConfigError(f"{name}={_shown(value)}{_u(unit)} is not a finite number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name}={value!r}{_u(unit)} is not a finite number")
    return v


def in_range(name: str, value: float, low: float, high: float, unit: str = "") -> float:
    """Require ``low <= value <= high``.

    Args:
        name: The field or option name.
        value: The value.
        low: Smallest allowed value.
        high: Largest allowed value.
        unit: Unit shown after the value in the message.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite or outside the range.
    """
    v = finite(name, value, unit)
    if not low <= v <= high:
        raise ConfigError(f"{name}={value!r}{_u(unit)} is outside [{low:g}, {high:g}]; give a value in range")
    return v


def positive(name: str, value: float, unit: str = "", limit: Limit | None = None) -> float:
    """Require a finite number > 0 (and at most ``limit``, if given).

    Args:
        name: The field or option name.
        value: The value.
        unit: Unit shown after the value in the message.
        limit: The largest allowed value (one of :mod:`coopnav.limits`).

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite, not positive or above the limit.
    """
    return _below(name, _above_zero(name, value, unit, strict=True), limit, unit)


def non_negative(name: str, value: float, unit: str = "", limit: Limit | None = None) -> float:
    """Require a finite number >= 0 (and at most ``limit``, if given).

    Args:
        name: The field or option name.
        value: The value.
        unit: Unit shown after the value in the message.
        limit: The largest allowed value (one of :mod:`coopnav.limits`).

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite, negative or above the limit.
    """
    return _below(name, _above_zero(name, value, unit, strict=False), limit, unit)


def at_most(name: str, value: float, limit: Limit, unit: str = "") -> float:
    """Require a finite number <= ``limit`` (of any sign: the lower bound is the caller's).

    Args:
        name: The field or option name.
        value: The value.
        limit: The largest allowed value (one of :mod:`coopnav.limits`).
        unit: Unit shown after the value in the message.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite or above the limit.
    """
    return _below(name, finite(name, value, unit), limit, unit)


def magnitude_at_most(name: str, value: float, limit: Limit, unit: str = "") -> float:
    """Require a finite number of either sign whose magnitude is at most ``limit`` (a coordinate).

    Args:
        name: The field or option name.
        value: The value.
        limit: The largest allowed magnitude (one of :mod:`coopnav.limits`).
        unit: Unit shown after the value in the message.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite or its magnitude is above the limit.
    """
    v = finite(name, value, unit)
    if abs(v) > limit.value:
        raise ConfigError(
            f"{name}={value!r}{_u(unit)} is beyond the limit of \u00b1{limit.value:g}{_u(unit)} ({limit.why}); "
            "give a smaller magnitude"
        )
    return v


def int_at_least(name: str, value: int, low: int, limit: Limit | None = None) -> int:
    """Require an integer >= ``low`` (and at most ``limit``, if given).

    Args:
        name: The field or option name.
        value: The value.
        low: Smallest allowed value.
        limit: The largest allowed value (one of :mod:`coopnav.limits`).

    Returns:
        The value.

    Raises:
        ConfigError: If the value is not an integer, is below ``low`` or above the limit.
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name}={value!r} must be an integer >= {low}")
    if value < low:
        raise ConfigError(f"{name}={value!r} must be an integer >= {low}")
    _below(name, value, limit, "")
    return value


def point_text(point: object) -> str:
    """A point as plain numbers for a message: ``(1.0, -2.5)``, never ``np.float64(1.0)``.

    Args:
        point: A sequence of numbers.

    Returns:
        The text.
    """
    values = [float(v) for v in point]  # type: ignore[attr-defined]
    return "(" + ", ".join(repr(v) for v in values) + ")"


def _above_zero(name: str, value: float, unit: str, *, strict: bool) -> float:
    v = finite(name, value, unit)
    if v < 0.0 or (strict and v == 0.0):
        raise ConfigError(f"{name}={value!r}{_u(unit)} must be {'>' if strict else '>='} 0")
    return v


def _below(name: str, value: float, limit: Limit | None, unit: str) -> float:
    if limit is None or value <= limit.value:
        return value
    # An integer too long to print usefully (10**30) is shown in float form.
    shown = _shown(value) if abs(value) >= _SHOWN_IN_FULL else repr(value)
    bound = f"{limit.value:g}{_u(unit)}"
    raise ConfigError(f"{name}={shown}{_u(unit)} is above the limit of {bound} ({limit.why}); give a smaller value")


def _shown(value: float) -> str:
    try:
        return f"{value:.3g}"
    except OverflowError:  # an integer beyond any float
        return f"(an integer of {int(value).bit_length()} bits)"


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""

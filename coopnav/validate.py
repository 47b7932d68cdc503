"""Value checks shared by every config dataclass and CLI option.

Each check names the value the way the caller's user knows it (a dataclass
field or a CLI option) and says what is allowed, in one line.
"""

from __future__ import annotations

import math

from coopnav.errors import ConfigError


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
    v = float(value)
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


def positive(name: str, value: float, unit: str = "") -> float:
    """Require a finite number > 0.

    Args:
        name: The field or option name.
        value: The value.
        unit: Unit shown after the value in the message.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite or not positive.
    """
    return _above_zero(name, value, unit, strict=True)


def non_negative(name: str, value: float, unit: str = "") -> float:
    """Require a finite number >= 0.

    Args:
        name: The field or option name.
        value: The value.
        unit: Unit shown after the value in the message.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If the value is not finite or negative.
    """
    return _above_zero(name, value, unit, strict=False)


def int_at_least(name: str, value: int, low: int) -> int:
    """Require an integer >= ``low``.

    Args:
        name: The field or option name.
        value: The value.
        low: Smallest allowed value.

    Returns:
        The value.

    Raises:
        ConfigError: If the value is not an integer or is below ``low``.
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name}={value!r} must be an integer >= {low}")
    if value < low:
        raise ConfigError(f"{name}={value!r} must be an integer >= {low}")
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


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""

"""Quantised fixed-width fields and the bit stream that packs them: the arithmetic of a modem frame.

A field turns a number into an unsigned integer of a fixed number of bits by
dividing by its quantum and rounding. Three kinds cover a status report:
``unsigned`` (depth, speed: 0 up to ``(2**bits - 1) * quantum``), ``signed``
(positions: symmetric about the mission datum, two's complement) and
``cyclic`` (course, time of day: reduced modulo ``2**bits * quantum``, so the
decoder needs a reference to undo the wrap).

Rounding to the nearest quantum leaves an error uniform in ``[-q/2, q/2]``,
whose standard deviation ``q / sqrt(12)`` (:attr:`Field.sigma`) is what an
estimator adds to the reported value's noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from coopnav.errors import CodecError

FieldKind = Literal["unsigned", "signed", "cyclic"]
_KINDS: tuple[FieldKind, ...] = ("unsigned", "signed", "cyclic")
#: A uniform error over one quantum has variance q**2 / 12.
_UNIFORM_VARIANCE_DIVISOR = 12.0


@dataclass(frozen=True, slots=True)
class Field:
    """One quantised field of a frame.

    Attributes:
        name: The record's attribute it carries (named in errors).
        bits: Its width in the frame.
        quantum: The value of one step (in the field's unit).
        kind: ``unsigned``, ``signed`` or ``cyclic`` (see the module docstring).
        unit: The unit shown in errors.
    """

    name: str
    bits: int
    quantum: float
    kind: FieldKind = "unsigned"
    unit: str = ""

    def __post_init__(self) -> None:
        if not 1 <= self.bits <= 64:
            raise CodecError(f"field {self.name}: bits={self.bits} must be 1 to 64")
        if not (math.isfinite(self.quantum) and self.quantum > 0.0):
            raise CodecError(f"field {self.name}: quantum={self.quantum!r} must be a positive number")
        if self.kind not in _KINDS:
            raise CodecError(f"field {self.name}: kind={self.kind!r}; use one of {', '.join(_KINDS)}")

    @property
    def steps(self) -> int:
        """How many codes the field has."""
        return 1 << self.bits

    @property
    def span(self) -> float:
        """A cyclic field's period: ``2**bits`` quanta."""
        return self.steps * self.quantum

    @property
    def largest(self) -> float:
        """The largest magnitude an unsigned or signed field carries."""
        top = self.steps - 1 if self.kind == "unsigned" else (self.steps >> 1) - 1
        return top * self.quantum

    @property
    def sigma(self) -> float:
        """The one-sigma rounding error of a value carried by this field."""
        return self.quantum / math.sqrt(_UNIFORM_VARIANCE_DIVISOR)

    def encode(self, value: float, frame: str, name: str | None = None) -> int:
        """The field's code for ``value`` (``name``: what errors call it, default the field's name).

        Raises:
            CodecError: If the value is not finite, or beyond an unsigned or signed field's reach.
        """
        name = self.name if name is None else name
        if not math.isfinite(value):
            raise CodecError(f"{frame}: {name}={value!r} is not a finite number; no frame can carry it")
        steps = round(value / self.quantum)
        if self.kind == "cyclic":
            return steps % self.steps
        low = 0 if self.kind == "unsigned" else -(self.steps >> 1) + 1
        high = self.steps - 1 if self.kind == "unsigned" else (self.steps >> 1) - 1
        if not low <= steps <= high:
            reach = f"0 to {self.largest:g}" if self.kind == "unsigned" else f"+-{self.largest:g}"
            raise CodecError(
                f"{frame}: {name}={value!r}{self.unit} is beyond its {self.bits}-bit field ({reach}{self.unit} "
                f"in steps of {self.quantum:g}); use a larger frame format"
                + (", or a mission datum nearer the vehicles" if self.kind == "signed" else "")
            )
        return steps % self.steps  # two's complement for a negative signed value

    def decode(self, code: int) -> float:
        """The value a code stands for (a cyclic field's in ``[0, span)``)."""
        if self.kind == "signed" and code >= self.steps >> 1:
            code -= self.steps
        return code * self.quantum

    def unwrap(self, code: int, reference: float) -> float:
        """A cyclic field's value: the one of its aliases nearest ``reference``."""
        base = self.decode(code)
        return base + self.span * round((reference - base) / self.span)


class BitWriter:
    """Fields packed most significant bit first into whole bytes."""

    def __init__(self) -> None:
        self._value = 0
        self._bits = 0

    @property
    def bits(self) -> int:
        """The bits written so far."""
        return self._bits

    def put(self, code: int, bits: int) -> None:
        """Append ``code`` (``0 <= code < 2**bits``) in ``bits`` bits."""
        if not 0 <= code < 1 << bits:
            raise CodecError(f"code {code} does not fit {bits} bits")
        self._value = (self._value << bits) | code
        self._bits += bits

    def to_bytes(self, size: int | None = None) -> bytes:
        """The stream, padded with zero bits to ``size`` bytes (default: the fewest whole bytes)."""
        used = -(-self._bits // 8)
        size = used if size is None else size
        if used > size:
            raise CodecError(f"{self._bits} bits do not fit a {size}-byte frame")
        return (self._value << (size * 8 - self._bits)).to_bytes(size, "big")


class BitReader:
    """The fields of a frame, read back in the order they were written."""

    def __init__(self, frame: bytes) -> None:
        self._value = int.from_bytes(frame, "big")
        self._left = len(frame) * 8

    def take(self, bits: int) -> int:
        """The next ``bits`` bits as an unsigned integer.

        Raises:
            CodecError: If the frame holds fewer bits than that.
        """
        if bits > self._left:
            raise CodecError(f"the frame ends {bits - self._left} bits early; it was cut short in transit")
        self._left -= bits
        return (self._value >> self._left) & ((1 << bits) - 1)

"""The one set of checks every reader applies to a record before coopnav uses it.

A bag's messages and a JSONL log's lines go through the same limits here, so a
log reads the same whatever its format: a range must be finite, non-negative,
within the longest believable range, between two known and distinct ends; every
time a record carries must be one a bag can hold. A record that fails is
rejected with one of the reasons below and counted by its reader in the
:class:`~coopnav.io.report.ReadReport`; it never refuses the whole log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from coopnav.errors import LogFormatError
from coopnav.messages import Message, StatusReport, StatusRequest

# Longer than any acoustic-modem link (low-frequency Micro-Modem links reach
# about 10-15 km), so only a garbage value exceeds it.
DEFAULT_MAX_RANGE_M = 20_000.0
# ROS1 stores seconds as uint32 and ROS2 as int32: the range both can hold.
MAX_SECONDS = 2**31

#: Why a range cannot be used (the bag reader's and the JSONL reader's alike).
RangeReason = Literal["not_finite", "negative", "absurd", "unknown_modem", "self_range"]
#: Why any record cannot be used: a range reason; ``invalid`` (a value no sensor
#: gives); ``bad_stamp`` (a time outside what a bag holds); ``duplicate`` (an
#: exact copy, dropped); ``conflicting_stamp`` (copies of one stamp that
#: disagree, every copy rejected); for JSONL lines also ``not_json``,
#: ``not_a_record``, ``unknown_type`` and ``malformed`` (a missing, unknown or
#: mistyped field).
Reason = (
    RangeReason
    | Literal["invalid", "bad_stamp", "duplicate", "conflicting_stamp", "not_json", "not_a_record", "unknown_type"]
    | Literal["malformed"]
)


@dataclass(frozen=True, slots=True)
class Rejection:
    """Why one record is rejected.

    Attributes:
        reason: The counted reason.
        detail: One line naming the value and the limit it breaks.
    """

    reason: Reason
    detail: str


class RecordRejectedError(LogFormatError):
    """One record (a JSONL line) that coopnav cannot use; its reader counts it and reads on.

    Attributes:
        reason: The counted reason.
        source: The record type it was counted under (``""`` if it has none).
    """

    def __init__(self, message: str, reason: Reason, source: str = "") -> None:
        """Keep the reason beside the message.

        Args:
            message: The one-line message.
            reason: The counted reason.
            source: The record type, if known.
        """
        super().__init__(message)
        self.reason: Reason = reason
        self.source = source


def record_time(record: Message) -> float:
    """The time a record entered the log (its bag time), by which every log is sorted.

    Args:
        record: A coopnav record.

    Returns:
        ``t_received`` for status reports and requests, ``t`` otherwise.
    """
    if isinstance(record, StatusReport | StatusRequest):
        return record.t_received
    return record.t


def range_rejection(
    value: float, src: str | None, dst: str | None, max_range_m: float = DEFAULT_MAX_RANGE_M
) -> Rejection | None:
    """Why a range cannot be used, or ``None`` if it can.

    Args:
        value: The range (m).
        src: The initiator's name (``None``: a modem the reader does not know).
        dst: The other end's name (``None`` likewise).
        max_range_m: Longest believable range (m).

    Returns:
        The rejection, or ``None``.
    """
    if not math.isfinite(value):
        return Rejection("not_finite", f"range_m={value!r} is not finite")
    if value < 0.0:
        return Rejection("negative", f"range_m={value!r} is negative")
    if value > max_range_m:
        return Rejection("absurd", f"range_m={value!r} m is longer than the {max_range_m:g} m limit")
    if src is None or dst is None:
        return Rejection("unknown_modem", "a range from or to a modem the topic map does not name")
    if src == dst:
        return Rejection("self_range", f"a range from {src!r} to itself")
    return None


def stamp_rejection(record: Message) -> Rejection | None:
    """Why a record's times cannot be used, or ``None`` if they can.

    Every time must be one a ROS bag can hold, ``[0, 2**31)`` s: a time outside
    it is a clock fault (a log converted from another format with its epoch
    lost, or a garbage value), and one such time would stretch the whole
    estimate's time line.

    Args:
        record: A record (already validated: its times are finite).

    Returns:
        The rejection, or ``None``.
    """
    for field in ("t", "t_sent", "t_received"):
        value = getattr(record, field, None)
        if value is not None and (rejection := time_rejection(value, type(record).__name__, field)) is not None:
            return rejection
    return None


def time_rejection(value: float, record: str, field: str) -> Rejection | None:
    """Why one time cannot be used (as :func:`stamp_rejection` says it), or ``None`` if it can.

    Args:
        value: The time (s, finite).
        record: The record type's name, for the detail.
        field: The time's field, likewise.

    Returns:
        The rejection, or ``None``.
    """
    if 0.0 <= value < MAX_SECONDS:
        return None
    return Rejection("bad_stamp", f"{record}.{field}={value!r} s is outside [0, {MAX_SECONDS}) s")

"""Times at the bag boundary: float seconds inside coopnav, integer nanoseconds in a bag.

A time becomes the nearest nanosecond of its exact float value on the way in
and ``ns / 10**9`` (correctly rounded) on the way out, so every time that is a
whole number of nanoseconds (``0.65``, ``3.2``, ``1722000000.5``) comes back
exactly and any other moves by less than half a nanosecond (``0.1 + 0.2`` is
read back as ``0.3``).
"""

from __future__ import annotations

import math
from typing import Any

from coopnav.errors import OutputError
from coopnav.io.screen import MAX_SECONDS

__all__ = ["MAX_SECONDS", "NS_PER_S", "from_ns", "header", "ros_time", "time_ns", "to_ns"]
NS_PER_S = 1_000_000_000


def to_ns(t: float, what: str = "t") -> int:
    """Seconds to the nearest nanosecond.

    Args:
        t: Time (s), in ``[0, 2**31)``.
        what: The field, for the message.

    Returns:
        Nanoseconds.

    Raises:
        OutputError: If ``t`` is negative, not finite or past 2038, which no bag can store.
    """
    if not (math.isfinite(t) and 0.0 <= t < MAX_SECONDS):
        raise OutputError(f"{what}={t!r} s cannot be stored in a ROS bag: times must be in [0, {MAX_SECONDS}) s")
    whole = math.floor(t)
    # t - floor(t) is exact, so only the sub-second product rounds.
    return whole * NS_PER_S + round((t - whole) * NS_PER_S)


def from_ns(ns: int) -> float:
    """Nanoseconds to seconds (the float nearest ``ns / 10**9``).

    Args:
        ns: Nanoseconds.

    Returns:
        Seconds.
    """
    return ns / NS_PER_S  # int / int is correctly rounded


def ros_time(store_types: dict[str, Any], ns: int) -> Any:
    """A ROS ``time`` / ``builtin_interfaces/msg/Time`` message.

    Args:
        store_types: The typestore's ``types``.
        ns: Nanoseconds.

    Returns:
        The message.
    """
    sec, nanosec = divmod(ns, NS_PER_S)
    return store_types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def time_ns(stamp: Any) -> int:
    """Nanoseconds of a ROS time message.

    Args:
        stamp: A message with ``sec`` and ``nanosec``.

    Returns:
        Nanoseconds.
    """
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def header(store_types: dict[str, Any], ns: int, frame_id: str = "", seq: int = 0) -> Any:
    """A ``std_msgs/msg/Header`` for either ROS generation.

    Args:
        store_types: The typestore's ``types``.
        ns: Stamp (ns).
        frame_id: The frame.
        seq: ROS1's sequence number (ROS2 headers have none; ignored there).

    Returns:
        The header.
    """
    cls = store_types["std_msgs/msg/Header"]
    stamp = ros_time(store_types, ns)
    if "seq" in cls.__dataclass_fields__:
        return cls(seq=seq, stamp=stamp, frame_id=frame_id)
    return cls(stamp=stamp, frame_id=frame_id)

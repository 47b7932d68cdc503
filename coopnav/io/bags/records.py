"""coopnav records as ROS messages and back (all but the Odometry ones).

Each record's bag time is the time it entered the log: ``t`` for most,
``t_received`` for a status report or request (their ``header.stamp``; the
send time is the ``sent`` field). ``StatusReport`` waypoints, optional in
coopnav, are a ``has_*`` flag plus two numbers in ROS (the numbers are zero
when the flag is false).

A ``RangeMeasurement`` becomes a ``ros_acomms`` ``AcousticRange`` so that a
simulated log and a real one read the same way: ``src``/``dest`` are modem ids
(the topic map names them), ``range_m`` is ``float32`` (so a range comes back
within half a float32 ulp, a relative ``2**-24``: 0.06 mm at 1 km), the
measurement is TWTT, and ``owtt`` is filled from a nominal sound speed for
tools that want it. The range's one-sigma noise has no field: the topic map
holds it per range topic, or per link.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from coopnav.io.bags import msgdefs
from coopnav.io.bags.rangetopics import RangeTopic
from coopnav.io.bags.stamps import from_ns, header, ros_time, time_ns, to_ns
from coopnav.io.screen import Rejection, range_rejection, record_time
from coopnav.messages import (
    CommsEvent,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
    StatusRequest,
    WaypointCommand,
)

# Only fills AcousticRange.owtt for other tools (coopnav reads range_m): the usual
# nominal sea-water value, inside the 1450-1550 m/s of most of the ocean.
NOMINAL_SOUND_SPEED_MS = 1500.0
_TWTT = 2  # AcousticRange.MEASUREMENT_TYPE_TWTT
_SOUND_SPEED_STATIC = 1  # AcousticRange.SPEED_OF_SOUND_SOURCE_STATIC
_PACKET_TYPE_UNKNOWN = -1  # CST.packet_type

CustomRecord = StatusReport | StatusRequest | CommsEvent | WaypointCommand | RelativeEstimate


def _wp(has: bool, north: float, east: float) -> tuple[float, float] | None:
    return (north, east) if has else None


def custom_message(types: dict[str, Any], record: CustomRecord) -> tuple[str, int, Any]:
    """One of coopnav's own records as its ``coopnav_msgs`` message.

    Args:
        types: The typestore's ``types``.
        record: The record.

    Returns:
        ``(msgtype, bag time in ns, message)``.
    """
    ns = to_ns(record_time(record), f"{type(record).__name__} time")
    head = header(types, ns, "ned")
    if isinstance(record, StatusReport):
        cur, nxt = record.current_wp, record.next_wp
        msg = types[msgdefs.STATUS_REPORT](
            header=head, sent=ros_time(types, to_ns(record.t_sent, "StatusReport.t_sent")), vehicle=record.vehicle,
            north=record.north, east=record.east, depth=record.depth, course=record.course, speed=record.speed,
            has_current_wp=cur is not None, current_wp_north=cur[0] if cur else 0.0,
            current_wp_east=cur[1] if cur else 0.0, has_next_wp=nxt is not None,
            next_wp_north=nxt[0] if nxt else 0.0, next_wp_east=nxt[1] if nxt else 0.0,
        )  # fmt: skip
        return msgdefs.STATUS_REPORT, ns, msg
    if isinstance(record, StatusRequest):
        sent = ros_time(types, to_ns(record.t_sent, "StatusRequest.t_sent"))
        return (
            msgdefs.STATUS_REQUEST,
            ns,
            types[msgdefs.STATUS_REQUEST](header=head, sent=sent, src=record.src, dst=record.dst),
        )
    if isinstance(record, CommsEvent):
        return (
            msgdefs.COMMS_EVENT,
            ns,
            types[msgdefs.COMMS_EVENT](
                header=head,
                kind=record.kind,
                packet=record.packet,
                src=record.src,
                dst=record.dst,
                detail=record.detail,
            ),
        )
    if isinstance(record, WaypointCommand):
        return msgdefs.WAYPOINT_COMMAND, ns, types[msgdefs.WAYPOINT_COMMAND](
            header=head, vehicle=record.vehicle, north=record.north, east=record.east, speed=record.speed,
            state=record.state,
        )  # fmt: skip
    return msgdefs.RELATIVE_ESTIMATE, ns, types[msgdefs.RELATIVE_ESTIMATE](
        header=head, offset_north=record.offset_north, offset_east=record.offset_east,
        covariance=np.array(record.covariance, dtype=np.float64),
    )  # fmt: skip


def custom_record(msgtype: str, msg: Any, t: float) -> CustomRecord:
    """A ``coopnav_msgs`` message as its coopnav record.

    Args:
        msgtype: The message type.
        msg: The message.
        t: Its stamp (s): ``t_received`` or ``t``.

    Returns:
        The record.

    Raises:
        MessageError: If a value is invalid.
        KeyError: If ``msgtype`` is not one of coopnav's types.
    """
    if msgtype == msgdefs.STATUS_REPORT:
        return StatusReport(
            from_ns(time_ns(msg.sent)), t, msg.vehicle, float(msg.north), float(msg.east), float(msg.depth),
            float(msg.course), float(msg.speed),
            _wp(bool(msg.has_current_wp), float(msg.current_wp_north), float(msg.current_wp_east)),
            _wp(bool(msg.has_next_wp), float(msg.next_wp_north), float(msg.next_wp_east)),
        )  # fmt: skip
    if msgtype == msgdefs.STATUS_REQUEST:
        return StatusRequest(from_ns(time_ns(msg.sent)), t, msg.src, msg.dst)
    if msgtype == msgdefs.COMMS_EVENT:
        return CommsEvent(t, msg.kind, msg.packet, msg.src, msg.dst, msg.detail)
    if msgtype == msgdefs.WAYPOINT_COMMAND:
        return WaypointCommand(t, msg.vehicle, float(msg.north), float(msg.east), float(msg.speed), msg.state)
    if msgtype == msgdefs.RELATIVE_ESTIMATE:
        c = [float(v) for v in msg.covariance]
        return RelativeEstimate(t, float(msg.offset_north), float(msg.offset_east), (c[0], c[1], c[2], c[3]))
    raise KeyError(msgtype)


def acoustic_range(types: dict[str, Any], record: RangeMeasurement, src_id: int, dst_id: int) -> tuple[int, Any]:
    """A range as a ``ros_acomms`` ``AcousticRange``.

    Args:
        types: The typestore's ``types``.
        record: The range.
        src_id: The initiator's modem id.
        dst_id: The other end's modem id.

    Returns:
        ``(bag time in ns, message)``.
    """
    ns = to_ns(record.t, "RangeMeasurement.t")
    cst_cls = types[msgdefs.CST]
    cst = cst_cls(
        **dict.fromkeys(cst_cls.__dataclass_fields__.keys() - {"__msgtype__"}, 0)
        | {"toa": ros_time(types, ns), "src": src_id, "dest": dst_id, "packet_type": _PACKET_TYPE_UNKNOWN}
    )
    msg = types[msgdefs.ACOUSTIC_RANGE](
        header=header(types, ns), measurement_type=_TWTT, speed_of_sound_source=_SOUND_SPEED_STATIC, src=src_id,
        dest=dst_id, owtt=record.range_m / NOMINAL_SOUND_SPEED_MS, tat=0.0, range_m=record.range_m,
        speed_of_sound_ms=NOMINAL_SOUND_SPEED_MS, cst=cst,
    )  # fmt: skip
    return ns, msg


def range_from(msg: Any, t: float, entry: RangeTopic) -> RangeMeasurement | Rejection:
    """An ``AcousticRange`` as a coopnav range, or why it cannot be one.

    Args:
        msg: The message.
        t: Its stamp (s).
        entry: Its topic's map entry: the modems' names, the longest believable range
            and the noise (the link's, else the topic's: :meth:`RangeTopic.sigma_between`).

    Returns:
        The range, or why it is rejected (the checks every reader shares,
        :func:`coopnav.io.screen.range_rejection`).
    """
    value = float(msg.range_m)
    modems = entry.names
    src, dst = modems.get(int(msg.src)), modems.get(int(msg.dest))
    rejection = range_rejection(value, src, dst, entry.max_range_m)
    if rejection is not None:
        return rejection
    assert src is not None  # range_rejection refuses unknown modems
    assert dst is not None
    return RangeMeasurement(t, src, dst, value, entry.sigma_between(src, dst))

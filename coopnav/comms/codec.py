"""Status reports and range requests to modem frames and back.

A frame carries a vehicle's modem address, not its name: :class:`Addresses`
is the fleet's table, the same on every vehicle. A packed frame's send time
is cyclic (modulo 46.6 h at 10 ms in ``micromodem32``), so decoding takes the
receiver's clock, ``t_received``, and picks the alias nearest it (right for
any latency under half the period). The decoded time is the nearest quantum
to the send time; where rounding alone puts it after the arrival it is set to
the arrival (a report cannot arrive before it was sent).

Round trip: ``decode(encode(r)) == r`` for ``float64``; for a packed format
each field differs by at most half its quantum (tested).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

from coopnav.comms.fields import BitReader, BitWriter, Field
from coopnav.comms.formats import FLAG_BITS, KIND_BITS, KIND_REPORT, KIND_REQUEST, FrameFormat
from coopnav.errors import CodecError
from coopnav.frames import wrap_angle
from coopnav.messages import Point2, StatusReport, StatusRequest

_DOUBLE = struct.Struct(">d")
_HEADER = struct.Struct(">BB")
_REPORT_DOUBLES = 6
_WAYPOINT_DOUBLES = 2
_CURRENT, _NEXT = 0b10, 0b01


@dataclass(frozen=True, slots=True)
class Addresses:
    """The fleet's modem addresses: a vehicle's is its index in ``vehicles``.

    Attributes:
        vehicles: The vehicles' names, each once.
    """

    vehicles: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(set(self.vehicles)) != len(self.vehicles):
            twice = sorted({v for v in self.vehicles if self.vehicles.count(v) > 1})
            raise CodecError(f"Addresses: {', '.join(map(repr, twice))} given twice; give each vehicle once")

    def of(self, vehicle: str, fmt: FrameFormat) -> int:
        """A vehicle's address, checked against the format's address width."""
        if vehicle not in self.vehicles:
            raise CodecError(f"{fmt.name}: vehicle {vehicle!r} has no modem address; add it to Addresses")
        address = self.vehicles.index(vehicle)
        if address >= fmt.max_vehicles:
            raise CodecError(
                f"{fmt.name}: vehicle {vehicle!r} has address {address}, beyond the format's "
                f"{fmt.address_bits}-bit addresses (< {fmt.max_vehicles}); use a larger frame format"
            )
        return address

    def name(self, address: int, fmt: FrameFormat) -> str:
        """The vehicle at an address."""
        if address >= len(self.vehicles):
            raise CodecError(f"{fmt.name}: a frame names address {address}, and the fleet has {len(self.vehicles)}")
        return self.vehicles[address]


def encode_report(report: StatusReport, fmt: FrameFormat, addresses: Addresses) -> bytes:
    """A status report as one frame (a packed format's whole frame, zero-padded).

    Raises:
        CodecError: If a value is beyond its field, or the vehicle has no address the format reaches.
    """
    flags = (_CURRENT if report.current_wp else 0) | (_NEXT if report.next_wp else 0)
    address = addresses.of(report.vehicle, fmt)
    if not fmt.packed:
        values = [report.t_sent, report.north, report.east, report.depth, report.course, report.speed]
        values += [c for wp in report.plan for c in wp]
        return _HEADER.pack(KIND_REPORT << FLAG_BITS | flags, address) + b"".join(map(_DOUBLE.pack, values))
    out = BitWriter()
    out.put(KIND_REPORT, KIND_BITS)
    out.put(flags, FLAG_BITS)
    out.put(address, fmt.address_bits)
    frame = f"{fmt.name} StatusReport from {report.vehicle}"
    for f, value in ((fmt.t_sent, report.t_sent), (fmt.north, report.north), (fmt.east, report.east),
                     (fmt.depth, report.depth), (fmt.course, report.course), (fmt.speed, report.speed)):  # fmt: skip
        out.put(f.encode(value, frame), f.bits)
    w = fmt.waypoint
    for label, wp in (("current_wp", report.current_wp), ("next_wp", report.next_wp)):
        for axis, value in zip(("north", "east"), wp or (), strict=False):
            out.put(w.encode(value, frame, f"{label} {axis}"), w.bits)
    return out.to_bytes(fmt.frame_bytes)


def encode_request(request: StatusRequest, fmt: FrameFormat, addresses: Addresses) -> bytes:
    """A range (status) request as one frame."""
    src, dst = addresses.of(request.src, fmt), addresses.of(request.dst, fmt)
    if not fmt.packed:
        return _HEADER.pack(KIND_REQUEST << FLAG_BITS, src) + bytes([dst]) + _DOUBLE.pack(request.t_sent)
    out = BitWriter()
    out.put(KIND_REQUEST, KIND_BITS)
    out.put(src, fmt.address_bits)
    out.put(dst, fmt.address_bits)
    out.put(fmt.t_sent.encode(request.t_sent, f"{fmt.name} StatusRequest from {request.src}"), fmt.t_sent.bits)
    return out.to_bytes(fmt.frame_bytes)


def decode(frame: bytes, fmt: FrameFormat, addresses: Addresses, t_received: float) -> StatusReport | StatusRequest:
    """The record a frame holds, received at ``t_received`` on the receiver's clock.

    Raises:
        CodecError: If the frame is cut short, of an unknown kind, or names an address the fleet lacks.
    """
    if not frame:
        raise CodecError(f"{fmt.name}: an empty frame; nothing to decode")
    if not fmt.packed:
        return _decode_doubles(frame, fmt, addresses, t_received)
    bits = BitReader(frame)
    kind = bits.take(KIND_BITS)
    if kind == KIND_REQUEST:
        src, dst = (addresses.name(bits.take(fmt.address_bits), fmt) for _ in range(2))
        t_sent = _sent(fmt.t_sent, bits.take(fmt.t_sent.bits), t_received)
        return StatusRequest(t_sent, t_received, src, dst)
    if kind != KIND_REPORT:
        raise CodecError(f"{fmt.name}: frame kind {kind} is neither a report ({KIND_REPORT}) nor a request "
                         f"({KIND_REQUEST}); is the link's format {fmt.name}?")  # fmt: skip
    flags = bits.take(FLAG_BITS)
    vehicle = addresses.name(bits.take(fmt.address_bits), fmt)
    t_sent = _sent(fmt.t_sent, bits.take(fmt.t_sent.bits), t_received)
    north, east, depth = (f.decode(bits.take(f.bits)) for f in (fmt.north, fmt.east, fmt.depth))
    course = float(wrap_angle(fmt.course.decode(bits.take(fmt.course.bits))))
    speed = fmt.speed.decode(bits.take(fmt.speed.bits))
    w = fmt.waypoint
    wps = [(w.decode(bits.take(w.bits)), w.decode(bits.take(w.bits))) if flags & bit else None
           for bit in (_CURRENT, _NEXT)]  # fmt: skip
    return StatusReport(t_sent, t_received, vehicle, north, east, depth, course, speed, wps[0], wps[1])


def _sent(f: Field, code: int, t_received: float) -> float:
    t = f.unwrap(code, t_received)
    # Rounding alone may put the send up to half a step after the arrival; more is a clock error,
    # which StatusReport refuses by name.
    return t_received if t_received < t <= t_received + f.quantum / 2.0 else t


def _decode_doubles(
    frame: bytes, fmt: FrameFormat, addresses: Addresses, t_received: float
) -> StatusReport | StatusRequest:
    if len(frame) < _HEADER.size:
        raise CodecError(f"{fmt.name}: the frame ends {_HEADER.size - len(frame)} bytes early; it was cut short")
    head, address = _HEADER.unpack_from(frame)
    kind, flags = head >> FLAG_BITS, head & ((1 << FLAG_BITS) - 1)
    if kind == KIND_REQUEST:
        doubles = _doubles(frame, fmt, _HEADER.size + 1, 1)
        return StatusRequest(doubles[0], t_received, addresses.name(address, fmt), addresses.name(frame[2], fmt))
    if kind != KIND_REPORT:
        raise CodecError(f"{fmt.name}: frame kind {kind} is neither a report nor a request")
    n_wp = bin(flags).count("1")
    v = _doubles(frame, fmt, _HEADER.size, _REPORT_DOUBLES + _WAYPOINT_DOUBLES * n_wp)
    wp_values: list[Point2] = [(v[i], v[i + 1]) for i in range(_REPORT_DOUBLES, len(v), _WAYPOINT_DOUBLES)]
    current = wp_values.pop(0) if flags & _CURRENT else None
    nxt = wp_values.pop(0) if flags & _NEXT else None
    north, east, depth, course, speed = v[1:_REPORT_DOUBLES]
    return StatusReport(v[0], t_received, addresses.name(address, fmt), north, east, depth, course, speed, current, nxt)


def _doubles(frame: bytes, fmt: FrameFormat, start: int, count: int) -> Sequence[float]:
    end = start + count * _DOUBLE.size
    if len(frame) < end:
        raise CodecError(f"{fmt.name}: the frame ends {end - len(frame)} bytes early; it was cut short")
    return struct.unpack_from(f">{count}d", frame, start)

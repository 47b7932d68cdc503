"""The frame formats a status report and a range request travel in, and what each costs in accuracy.

* ``micromodem32``: the WHOI micro-modem's 32-byte rate-0 frame. Positions at
  1 cm within 83 km of the mission datum, time at 10 ms modulo 46.6 h, course at
  0.022 deg, speed at 1 cm/s to 20 m/s, depth at 0.2 m to 13 km, the two
  waypoints at 5 cm: 214 bits.
* ``mini96``: a 96-byte frame (ros_acomms' miniframe size) with every field at
  millimetre (and millisecond) resolution: 303 bits, so the frame is mostly
  unused, but nothing of the report is lost that a vehicle's DR could know.
* ``float64``: every number as an IEEE double, as a log or a wired link carries
  it; as long as the report needs (82 bytes with both waypoints), no rounding.

Each field's quantum was set so its rounding error is far under what it
carries: the 1 cm position step (sigma 2.9 mm) against DR errors of metres,
the 10 ms time step (sigma 2.9 ms, 4 mm at 1.5 m/s) against a modem's
timing. :meth:`FrameFormat.position_sigma_m` is what an estimator adds to a
reported position's noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coopnav.comms.fields import Field
from coopnav.errors import CodecError

#: Frame kinds (the first 4 bits of every packed frame; a byte in ``float64``).
KIND_REPORT = 1
KIND_REQUEST = 2
KIND_BITS = 4
#: Presence bits of the two waypoints.
FLAG_BITS = 2
_TAU = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class FrameFormat:
    """One frame format: its size on the air and, for a packed format, each field's width and step.

    Attributes:
        name: The format's name (``micromodem32``, ``mini96``, ``float64``).
        frame_bytes: The modem's frame size (bytes; a packed frame is always sent whole). For
            ``float64`` the largest report it writes.
        address_bits: Width of a vehicle's modem address.
        t_sent: The send time (cyclic: the receiver's clock picks the alias).
        north: North of the mission datum.
        east: East of the mission datum.
        depth: Depth.
        course: Course (cyclic over a turn).
        speed: Speed.
        waypoint: Each waypoint coordinate.
        packed: Whether fields are bit-packed (``False``: IEEE doubles, the fields unused).
    """

    name: str
    frame_bytes: int
    address_bits: int
    t_sent: Field
    north: Field
    east: Field
    depth: Field
    course: Field
    speed: Field
    waypoint: Field
    packed: bool = True

    def __post_init__(self) -> None:
        if self.packed and self.report_bits > self.frame_bytes * 8:
            raise CodecError(
                f"frame format {self.name}: a report needs {self.report_bits} bits, more than its "
                f"{self.frame_bytes} bytes; narrow a field or enlarge the frame"
            )

    @property
    def report_bits(self) -> int:
        """The bits a status report with both waypoints takes."""
        return (KIND_BITS + FLAG_BITS + self.address_bits + self.t_sent.bits + self.north.bits + self.east.bits
                + self.depth.bits + self.course.bits + self.speed.bits + 4 * self.waypoint.bits)  # fmt: skip

    @property
    def request_bits(self) -> int:
        """The bits a range (status) request takes."""
        return KIND_BITS + 2 * self.address_bits + self.t_sent.bits

    @property
    def max_vehicles(self) -> int:
        """How many vehicles its addresses reach."""
        return 1 << self.address_bits

    def position_sigma_m(self, speed_mps: float = 0.0) -> float:
        """One-sigma error of a reported position per axis (m): its rounding and that of its time at ``speed_mps``."""
        if not self.packed:
            return 0.0
        return math.hypot(max(self.north.sigma, self.east.sigma), speed_mps * self.t_sent.sigma)


def _packed(name: str, frame_bytes: int, address_bits: int, *, t_bits: int, t_q: float, pos_bits: int, pos_q: float,
            depth_bits: int, depth_q: float, course_bits: int, speed_bits: int, speed_q: float, wp_bits: int,
            wp_q: float) -> FrameFormat:  # fmt: skip
    position = {axis: Field(axis, pos_bits, pos_q, "signed", " m") for axis in ("north", "east")}
    return FrameFormat(
        name, frame_bytes, address_bits,
        t_sent=Field("t_sent", t_bits, t_q, "cyclic", " s"),
        north=position["north"], east=position["east"],
        depth=Field("depth", depth_bits, depth_q, "signed", " m"),  # signed: a surfaced depth sensor reads < 0
        course=Field("course", course_bits, _TAU / (1 << course_bits), "cyclic", " rad"),
        speed=Field("speed", speed_bits, speed_q, "unsigned", " m/s"),
        waypoint=Field("waypoint", wp_bits, wp_q, "signed", " m"),
    )  # fmt: skip


MICROMODEM_32 = _packed("micromodem32", 32, 6, t_bits=24, t_q=0.01, pos_bits=24, pos_q=0.01, depth_bits=17,
                        depth_q=0.2, course_bits=14, speed_bits=11, speed_q=0.01, wp_bits=22, wp_q=0.05)  # fmt: skip
MINI_96 = _packed("mini96", 96, 8, t_bits=32, t_q=0.001, pos_bits=32, pos_q=0.001, depth_bits=25, depth_q=0.001,
                  course_bits=24, speed_bits=16, speed_q=0.001, wp_bits=32, wp_q=0.001)  # fmt: skip
#: Header byte, address byte, six doubles, four waypoint doubles.
_FLOAT64_MAX_BYTES = 2 + 8 * 10
#: Its fields are never used (doubles carry every value); mini96's stand in, so the type is one.
FLOAT64 = FrameFormat(
    "float64", _FLOAT64_MAX_BYTES, 8, MINI_96.t_sent, MINI_96.north, MINI_96.east, MINI_96.depth, MINI_96.course,
    MINI_96.speed, MINI_96.waypoint, packed=False,
)  # fmt: skip

FORMATS: dict[str, FrameFormat] = {f.name: f for f in (MICROMODEM_32, MINI_96, FLOAT64)}


def frame_format(name: str) -> FrameFormat:
    """The named frame format.

    Raises:
        CodecError: If there is no such format (the message lists them).
    """
    try:
        return FORMATS[name]
    except KeyError:
        raise CodecError(f"frame format {name!r} is unknown; use one of {', '.join(FORMATS)}") from None

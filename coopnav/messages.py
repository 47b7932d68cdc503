"""Typed, immutable message records: coopnav's vocabulary.

Every record is a frozen, slotted dataclass validated on construction, so an
estimator never sees a NaN position or a negative range. Times are float
seconds on the log's own time base (nanoseconds appear only at the bag
boundary). Positions are NED metres, angles radians from north toward east
(see :mod:`coopnav.frames`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from coopnav import fieldchecks as check
from coopnav.errors import MessageError
from coopnav.frames import FloatArray

Point2 = tuple[float, float]


#: The parts of a waypoint, as messages name them.
_WAYPOINT_PARTS = (".north", ".east")
_COVARIANCE_SIZE = 4  # row-major 2x2


@dataclass(frozen=True, slots=True)
class NavSample:
    """A vehicle's own dead-reckoned navigation solution.

    Attributes:
        t: Time (s).
        vehicle: Vehicle name.
        north: DR north position (m).
        east: DR east position (m).
        depth: Depth (m, positive down).
        heading: Heading (rad from north toward east).
        speed: Speed through the water (m/s, >= 0).
    """

    t: float
    vehicle: str
    north: float
    east: float
    depth: float
    heading: float
    speed: float

    def __post_init__(self) -> None:
        check.vehicle("NavSample", "vehicle", self.vehicle)
        check.finite(
            "NavSample", t=self.t, north=self.north, east=self.east, depth=self.depth,
            heading=self.heading, speed=self.speed,
        )  # fmt: skip
        check.non_negative("NavSample", speed=self.speed)


@dataclass(frozen=True, slots=True)
class RangeMeasurement:
    """An acoustic range between two vehicles, or a vehicle and a fixed beacon.

    Attributes:
        t: Time the range applies to (s).
        src: Name of the vehicle that initiated the ranging.
        dst: Name of the vehicle or beacon ranged to.
        range_m: Measured slant range (m, >= 0).
        sigma_m: One-sigma range noise (m, > 0).
    """

    t: float
    src: str
    dst: str
    range_m: float
    sigma_m: float

    def __post_init__(self) -> None:
        check.vehicle("RangeMeasurement", "src", self.src)
        check.vehicle("RangeMeasurement", "dst", self.dst)
        if self.src == self.dst:
            raise MessageError(f"RangeMeasurement from {self.src!r} to itself; src and dst must differ")
        check.finite("RangeMeasurement", t=self.t, range_m=self.range_m, sigma_m=self.sigma_m)
        check.non_negative("RangeMeasurement", range_m=self.range_m)
        if self.sigma_m <= 0.0:
            raise MessageError(f"RangeMeasurement.sigma_m={self.sigma_m!r} must be > 0")


@dataclass(frozen=True, slots=True)
class StatusReport:
    """What the leader tells the follower over the modem: its *estimated* state.

    Attributes:
        t_sent: Time the LV sent the report, on its own clock (s).
        t_received: Time the FV received it (s, >= t_sent).
        vehicle: The reporting vehicle.
        north: Reported (DR) north position (m).
        east: Reported (DR) east position (m).
        depth: Reported depth (m).
        course: Reported course (rad).
        speed: Reported speed (m/s, >= 0).
        current_wp: The waypoint the LV is heading to, ``(north, east)``, if any.
        next_wp: The waypoint after that, if any.
    """

    t_sent: float
    t_received: float
    vehicle: str
    north: float
    east: float
    depth: float
    course: float
    speed: float
    current_wp: Point2 | None = None
    next_wp: Point2 | None = None

    def __post_init__(self) -> None:
        check.vehicle("StatusReport", "vehicle", self.vehicle)
        check.finite(
            "StatusReport", t_sent=self.t_sent, t_received=self.t_received, north=self.north,
            east=self.east, depth=self.depth, course=self.course, speed=self.speed,
        )  # fmt: skip
        check.non_negative("StatusReport", speed=self.speed)
        if self.t_received < self.t_sent:
            raise MessageError(
                f"StatusReport received at t={self.t_received!r} before it was sent at "
                f"t={self.t_sent!r}; check the two clocks"
            )
        for name, wp in (("current_wp", self.current_wp), ("next_wp", self.next_wp)):
            if wp is not None:
                check.parts("StatusReport", name, wp, _WAYPOINT_PARTS)

    @property
    def plan(self) -> tuple[Point2, ...]:
        """The waypoints the LV says it will still fly to, in order (current, then next)."""
        return tuple(wp for wp in (self.current_wp, self.next_wp) if wp is not None)


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """A vehicle's true pose, present only in simulated or surveyed logs.

    Attributes:
        t: Time (s).
        vehicle: Vehicle name.
        north: True north position (m).
        east: True east position (m).
        depth: True depth (m).
        heading: True heading (rad).
    """

    t: float
    vehicle: str
    north: float
    east: float
    depth: float
    heading: float

    def __post_init__(self) -> None:
        check.vehicle("GroundTruth", "vehicle", self.vehicle)
        check.finite(
            "GroundTruth", t=self.t, north=self.north, east=self.east, depth=self.depth,
            heading=self.heading,
        )  # fmt: skip


EstimateStatus = Literal["ok", "prior", "ambiguous", "inconsistent"]
ESTIMATE_STATUSES: tuple[EstimateStatus, ...] = ("ok", "prior", "ambiguous", "inconsistent")


@dataclass(frozen=True, slots=True)
class RelativeEstimate:
    """An estimate of the relative-navigation correction.

    The offset is what the FV adds to the LV's reported position so that the
    corrected LV position, relative to the FV's own DR, matches the true
    relative position (the thesis's Eq. 24).

    Attributes:
        t: Time the estimate applies to (s).
        offset_north: Correction, north component (m).
        offset_east: Correction, east component (m).
        covariance: Row-major 2x2 covariance of the offset (m^2).
        status: How far to trust it (:data:`ESTIMATE_STATUSES`): ``"ok"``; ``"prior"`` (no
            range has constrained it yet: the covariance is the prior's); ``"ambiguous"``
            (the ranges fit another, distinct correction about as well, such as a straight
            run's mirror image: the covariance spans the alternatives); ``"inconsistent"``
            (the ranges do not fit the estimate within their noise).
    """

    t: float
    offset_north: float
    offset_east: float
    covariance: tuple[float, float, float, float]
    status: EstimateStatus = "ok"

    def __post_init__(self) -> None:
        check.finite(
            "RelativeEstimate", t=self.t, offset_north=self.offset_north,
            offset_east=self.offset_east,
        )  # fmt: skip
        if not isinstance(self.status, str) or self.status not in ESTIMATE_STATUSES:
            raise MessageError(f"RelativeEstimate.status={self.status!r}: choose one of {', '.join(ESTIMATE_STATUSES)}")
        flat = self.covariance
        if not isinstance(flat, tuple | list) or len(flat) != _COVARIANCE_SIZE or not all(map(check.is_real, flat)):
            raise MessageError(f"RelativeEstimate.covariance={check.shown(flat)} must be a tuple of 4 numbers")
        nn, ne, en, ee = map(float, flat)
        if not all(map(math.isfinite, (nn, ne, en, ee))):
            raise MessageError(f"RelativeEstimate.covariance={self.covariance!r} is not finite")
        scale = max(1.0, abs(nn), abs(ne), abs(en), abs(ee))
        # Symmetry and PSD are checked to the precision a float64 2x2 product keeps. The smaller
        # eigenvalue of the symmetric part in closed form (every smoothed estimate is checked:
        # numpy's eigvalsh on a 2x2 cost more than the estimate's own arithmetic).
        tol = 1e-9 * scale
        off = (ne + en) / 2.0
        smallest = (nn + ee) / 2.0 - math.hypot((nn - ee) / 2.0, off)
        if abs(ne - en) > tol or smallest < -tol:
            raise MessageError(
                f"RelativeEstimate.covariance={self.covariance!r} is not symmetric positive semi-definite"
            )

    @property
    def offset(self) -> FloatArray:
        """The offset as a ``(north, east)`` array."""
        return np.array([self.offset_north, self.offset_east])

    @property
    def cov(self) -> FloatArray:
        """The covariance as a 2x2 array."""
        return np.array(self.covariance, dtype=np.float64).reshape(2, 2)


@dataclass(frozen=True, slots=True)
class StatusRequest:
    """A request, over the modem, for a vehicle's status report.

    Attributes:
        t_sent: Time the requester sent it (s).
        t_received: Time it arrived (s, >= t_sent).
        src: The requesting vehicle.
        dst: The vehicle asked.
    """

    t_sent: float
    t_received: float
    src: str
    dst: str

    def __post_init__(self) -> None:
        check.vehicle("StatusRequest", "src", self.src)
        check.vehicle("StatusRequest", "dst", self.dst)
        check.finite("StatusRequest", t_sent=self.t_sent, t_received=self.t_received)
        if self.t_received < self.t_sent:
            raise MessageError(
                f"StatusRequest received at t={self.t_received!r} before it was sent at t={self.t_sent!r}"
            )


@dataclass(frozen=True, slots=True)
class WaypointCommand:
    """A vehicle's behaviour commanding a new waypoint (logged when it changes).

    Attributes:
        t: Time (s).
        vehicle: The vehicle.
        north: Waypoint north (m).
        east: Waypoint east (m).
        speed: Commanded speed (m/s, >= 0).
        state: The behaviour's state when it commanded it (e.g. ``"transit"``).
    """

    t: float
    vehicle: str
    north: float
    east: float
    speed: float
    state: str = ""

    def __post_init__(self) -> None:
        check.vehicle("WaypointCommand", "vehicle", self.vehicle)
        check.text("WaypointCommand", state=self.state)
        check.finite("WaypointCommand", t=self.t, north=self.north, east=self.east, speed=self.speed)
        check.non_negative("WaypointCommand", speed=self.speed)


@dataclass(frozen=True, slots=True)
class CommsEvent:
    """Something that happened on the acoustic channel.

    Attributes:
        t: Time (s).
        kind: What happened, e.g. ``"sent"``, ``"delivered"``, ``"lost"``,
            ``"lost_dead_zone"``, ``"queued"``, ``"dropped_queue_full"``.
        packet: The packet type: ``"status_request"``, ``"status"`` or ``"range"``.
        src: Sending vehicle.
        dst: Addressed vehicle.
        detail: Free text (e.g. the range at the time).
    """

    t: float
    kind: str
    packet: str
    src: str
    dst: str
    detail: str = ""

    def __post_init__(self) -> None:
        # One chained comparison for the usual all-str case; check.text names a field only when one is not.
        if not type(self.kind) is type(self.packet) is type(self.src) is type(self.dst) is type(self.detail) is str:
            check.text("CommsEvent", kind=self.kind, packet=self.packet, src=self.src, dst=self.dst, detail=self.detail)
        for name in ("kind", "packet"):
            if not getattr(self, name):
                raise MessageError(f"CommsEvent.{name} is empty")
        check.finite("CommsEvent", t=self.t)


Message = (
    NavSample
    | RangeMeasurement
    | StatusReport
    | StatusRequest
    | GroundTruth
    | WaypointCommand
    | CommsEvent
    | RelativeEstimate
)

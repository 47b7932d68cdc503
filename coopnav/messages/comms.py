"""What the vehicles say to each other over the acoustic link: status, requests, waypoints, and the link's events."""

from __future__ import annotations

from dataclasses import dataclass

from coopnav import fieldchecks as check
from coopnav.errors import MessageError

Point2 = tuple[float, float]

#: The parts of a waypoint, as messages name them.
_WAYPOINT_PARTS = (".north", ".east")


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

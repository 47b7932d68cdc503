"""Line-of-sight (LOS) waypoint following.

A leg runs from the previous waypoint to the active one. The vehicle steers at
the point ``lookahead`` metres along the leg ahead of its own projection onto
the leg (classic LOS), which pulls it onto the track with a time constant of
about ``lookahead / speed`` instead of pure pursuit's drift with the current.
A waypoint counts as reached when the vehicle is inside the arrival radius or
has passed it along the leg: the workbench rule of the thesis (Appendix C,
"within the watch radius or passed the waypoint"), so a vehicle pushed off track
does not circle back to a point it has already gone by.

Waypoints are ``(north, east)`` tuples of floats in metres; headings are radians
from north toward east (:mod:`coopnav.frames`). The per-step functions use
plain floats and :mod:`math` (see :mod:`sim.vehicle` for why).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from coopnav import validate
from coopnav.errors import ConfigError

#: A waypoint or position ``(north, east)`` in metres.
Waypoint = tuple[float, float]

#: Legs shorter than this have no usable direction; guidance falls back to pure pursuit.
DEGENERATE_LEG_M = 1e-9


@dataclass(frozen=True, slots=True)
class GuidanceParams:
    """Settings of the LOS waypoint follower.

    Attributes:
        arrival_radius_m: Distance from a waypoint at which it counts as reached.
        lookahead_m: LOS lookahead distance along the track.
    """

    arrival_radius_m: float = 5.0
    lookahead_m: float = 15.0

    def __post_init__(self) -> None:
        validate.positive("arrival_radius_m", self.arrival_radius_m, "m")
        validate.positive("lookahead_m", self.lookahead_m, "m")


def los_heading(north: float, east: float, prev_wp: Waypoint, wp: Waypoint, lookahead: float) -> float:
    """The LOS heading command for the leg ``prev_wp -> wp``.

    The vehicle at ``(north, east)`` is projected onto the (infinite) track line;
    the command points at the track point ``lookahead`` metres beyond that
    projection. With a cross-track error ``e`` this is the track's course minus
    ``atan(e / lookahead)``. When the leg has no length the command is pure
    pursuit of ``wp`` (and 0, north, if the vehicle sits exactly on it), so the
    result is never NaN for finite inputs.

    Args:
        north: Vehicle position north, metres.
        east: Vehicle position east, metres.
        prev_wp: Start of the leg ``(north, east)``.
        wp: End of the leg, the active waypoint.
        lookahead: Lookahead distance along the track, metres, > 0.

    Returns:
        The heading command in radians, in ``(-pi, pi]`` as :func:`math.atan2` gives.
    """
    pn, pe = prev_wp
    wn, we = wp
    dn = wn - pn
    de = we - pe
    length = math.hypot(dn, de)
    if length < DEGENERATE_LEG_M:
        return math.atan2(we - east, wn - north)
    un = dn / length
    ue = de / length
    # Cross-track error along the starboard normal (-ue, un) of the track.
    cross = (east - pe) * un - (north - pn) * ue
    # Target minus vehicle = lookahead * track direction - cross * starboard normal.
    return math.atan2(lookahead * ue - cross * un, lookahead * un + cross * ue)


def reached(north: float, east: float, prev_wp: Waypoint, wp: Waypoint, arrival_radius: float) -> bool:
    """Whether the vehicle has reached ``wp`` on the leg from ``prev_wp``.

    True inside the arrival radius, or when the vehicle's projection onto the
    track lies beyond the leg's end (it has passed the waypoint, however far off
    track). A leg without length is reached by the radius only.

    Args:
        north: Vehicle position north, metres.
        east: Vehicle position east, metres.
        prev_wp: Start of the leg ``(north, east)``.
        wp: End of the leg, the waypoint tested.
        arrival_radius: Arrival radius, metres.

    Returns:
        True if the waypoint is reached.
    """
    wn, we = wp
    to_n = north - wn
    to_e = east - we
    if to_n * to_n + to_e * to_e <= arrival_radius * arrival_radius:
        return True
    pn, pe = prev_wp
    # Past the end <=> the vehicle lies ahead of wp along the leg direction;
    # the dot product with the unnormalised direction has the same sign.
    return to_n * (wn - pn) + to_e * (we - pe) > 0.0


def cross_track_error(north: float, east: float, prev_wp: Waypoint, wp: Waypoint) -> float:
    """Signed distance of the vehicle from the track line ``prev_wp -> wp``.

    Args:
        north: Vehicle position north, metres.
        east: Vehicle position east, metres.
        prev_wp: Start of the leg ``(north, east)``.
        wp: End of the leg.

    Returns:
        The cross-track error in metres, positive to starboard (right) of the
        track direction; 0 for a leg without length, which has no direction.
    """
    pn, pe = prev_wp
    dn = wp[0] - pn
    de = wp[1] - pe
    length = math.hypot(dn, de)
    if length < DEGENERATE_LEG_M:
        return 0.0
    return ((east - pe) * dn - (north - pn) * de) / length


class WaypointFollower:
    """Steers along a waypoint list with LOS guidance, advancing as each is reached.

    Attributes:
        index: Index of the active waypoint; ``len(waypoints)`` once all are reached.
        prev_wp: Start of the active leg (the start position, then each reached waypoint).
    """

    __slots__ = ("_lookahead", "_radius", "_waypoints", "index", "prev_wp")

    def __init__(self, waypoints: Sequence[Waypoint], params: GuidanceParams, start: Waypoint) -> None:
        """Start following ``waypoints`` from ``start``.

        Args:
            waypoints: The waypoints ``(north, east)`` in order, at least one.
            params: Arrival radius and lookahead.
            start: The vehicle's start position: the first leg begins here.

        Raises:
            ConfigError: If there are no waypoints or a coordinate is not finite.
        """
        if len(waypoints) == 0:
            raise ConfigError("waypoints=[] is empty; give at least one (north, east) waypoint")
        checked: list[Waypoint] = []
        for i, point in enumerate((start, *waypoints)):
            name = "start" if i == 0 else f"waypoints[{i - 1}]"
            if len(point) != 2:
                raise ConfigError(f"{name}={point!r} must be (north, east)")
            checked.append((validate.finite(f"{name}[0]", point[0], "m"), validate.finite(f"{name}[1]", point[1], "m")))
        self.prev_wp: Waypoint = checked[0]
        self._waypoints: tuple[Waypoint, ...] = tuple(checked[1:])
        self._radius = params.arrival_radius_m
        self._lookahead = params.lookahead_m
        self.index = 0

    @property
    def waypoints(self) -> tuple[Waypoint, ...]:
        """The waypoints, as validated floats."""
        return self._waypoints

    @property
    def done(self) -> bool:
        """Whether every waypoint has been reached."""
        return self.index >= len(self._waypoints)

    @property
    def active(self) -> Waypoint | None:
        """The waypoint being steered for (``None`` once all are reached)."""
        return None if self.done else self._waypoints[self.index]

    def advance(self, north: float, east: float) -> int:
        """Move on past every waypoint now reached.

        Args:
            north: Vehicle position north, metres.
            east: Vehicle position east, metres.

        Returns:
            How many waypoints were passed.
        """
        passed = 0
        while (wp := self.active) is not None and reached(north, east, self.prev_wp, wp, self._radius):
            self.prev_wp = wp
            self.index += 1
            passed += 1
        return passed

    def heading(self, north: float, east: float) -> float | None:
        """Advance past every waypoint now reached, then the LOS command for the active leg.

        Args:
            north: Vehicle position north, metres.
            east: Vehicle position east, metres.

        Returns:
            The heading command in radians, or ``None`` once the last waypoint is reached.
        """
        self.advance(north, east)
        wp = self.active
        return None if wp is None else los_heading(north, east, self.prev_wp, wp, self._lookahead)

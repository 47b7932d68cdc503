"""Dead reckoning forward: where a vehicle is after holding its heading and speed.

The one extrapolation every consumer of a DR pose or a status report uses: the
estimators' DR tracks past their last sample, the FV placing test points from
the LV's last report, and the planner's LV estimate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


def dead_reckon(north: float, east: float, heading: float, speed: float, dt: float) -> tuple[float, float]:
    """The position ``dt`` seconds on along ``heading`` at ``speed``.

    Args:
        north: Start north (m).
        east: Start east (m).
        heading: Heading or course (rad from north toward east).
        speed: Speed (m/s).
        dt: Time ahead (s); negative goes back.

    Returns:
        ``(north, east)``.
    """
    travel = speed * dt
    return north + travel * math.cos(heading), east + travel * math.sin(heading)


def follow_route(
    north: float,
    east: float,
    course: float,
    speed: float,
    dt: float,
    route: Sequence[tuple[float, float]],
    *,
    stop_at_end: bool = False,
) -> tuple[float, float, float, int]:
    """Where a vehicle flying ``route`` at ``speed`` is ``dt`` seconds on.

    The vehicle goes straight to each route point in turn; past the last one it
    stops there if ``stop_at_end`` (the route is its whole plan), else carries
    on along the last leg's course. With an empty route this is
    :func:`dead_reckon` along ``course``.

    Args:
        north: Start north (m).
        east: Start east (m).
        course: Course now (rad), kept while no route point is left.
        speed: Speed (m/s, >= 0).
        dt: Time ahead (s, >= 0).
        route: The points still to reach, in order.
        stop_at_end: The vehicle stops at the last route point.

    Returns:
        ``(north, east, course, passed)``: the position, the course there and how
        many route points were passed.
    """
    left = max(speed * dt, 0.0)
    passed = 0
    for wp_north, wp_east in route:
        leg = math.hypot(wp_north - north, wp_east - east)
        if leg > 0.0:
            course = math.atan2(wp_east - east, wp_north - north)
        if leg > left:
            north, east = north + left * math.cos(course), east + left * math.sin(course)
            return north, east, course, passed
        north, east, left = wp_north, wp_east, left - leg
        passed += 1
    if stop_at_end and passed:
        return north, east, course, passed
    return north + left * math.cos(course), east + left * math.sin(course), course, passed


def fly_reported_plan(
    north: float, east: float, course: float, speed: float, dt: float, route: Sequence[tuple[float, float]]
) -> tuple[float, float, float, int]:
    """Where a vehicle that reported a plan is ``dt`` seconds on: :func:`follow_route`, two rules added.

    The course stays the reported one on the first leg (the course of the
    track it flies, not the bearing to the waypoint from a point slightly off
    it), and the vehicle is held at its last known waypoint: it turns there onto
    a leg nobody has reported, so holding it errs by at most the distance flown
    since, where carrying straight on errs by up to twice that.

    Args:
        north: Reported north (m).
        east: Reported east (m).
        course: Reported course (rad).
        speed: Reported speed (m/s).
        dt: Time since the report (s, >= 0).
        route: The waypoints it reported still to fly to.

    Returns:
        ``(north, east, course, passed)`` as :func:`follow_route`.
    """
    north, east, leg_course, passed = follow_route(north, east, course, speed, dt, route, stop_at_end=True)
    return north, east, course if passed == 0 else leg_course, passed

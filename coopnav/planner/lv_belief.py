"""What the FV believes the LV is doing: its last report flown forward along the LV's plan.

A status report gives the LV's position at its send time, its course and
speed, and its current and next waypoints. Between reports the FV predicts
the LV along that plan: to the current waypoint, then on toward the next.
Past the next waypoint the plan is used up (the report says nothing of the
waypoint after it), so the prediction has no current waypoint and the FV
knows it is guessing. This is what lets the FV ride through a short
communications drop-out instead of loitering at once.
"""

from __future__ import annotations

import dataclasses
import math

from coopnav.errors import MessageError
from coopnav.messages import Point2, RelativeEstimate, StatusReport
from coopnav.models.motion import fly_reported_plan


def predict_report(report: StatusReport, t: float) -> StatusReport:
    """The report the LV would send at ``t`` if it flew its reported plan.

    The LV is moved from its reported position at ``report.speed`` for
    ``t - report.t_sent`` seconds along its current and next waypoints, and held
    (speed 0) at the last (:func:`~coopnav.models.motion.fly_reported_plan`).
    Waypoints passed drop out of the predicted report.

    Args:
        report: The latest report received.
        t: The prediction time (s, not before ``report.t_sent``).

    Returns:
        A report sent and received at ``t`` with the predicted state.

    Raises:
        MessageError: If ``t`` is not finite or precedes the report's send time.
    """
    if not math.isfinite(t) or t < report.t_sent:
        raise MessageError(f"prediction time t={t!r} precedes StatusReport.t_sent={report.t_sent!r}")
    route = report.plan
    north, east, course, passed = fly_reported_plan(
        report.north, report.east, report.course, report.speed, t - report.t_sent, route
    )
    left = route[passed:]
    stopped = bool(route) and passed == len(route)
    return dataclasses.replace(
        report,
        speed=0.0 if stopped else report.speed,
        t_sent=float(t),
        t_received=float(t),
        north=float(north),
        east=float(east),
        course=float(course),
        current_wp=left[0] if left else None,
        next_wp=left[1] if len(left) > 1 else None,
    )


def is_retask(report: StatusReport, known: tuple[Point2, ...]) -> bool:
    """Whether a report changes the LV's plan rather than advancing along the one known.

    A report whose current waypoint is one the FV already knew (the current
    or next of the followed plan) is the LV flying that plan; any other
    waypoint is a new plan (an obstacle, a retasking), which the FV must act
    on at once.

    Args:
        report: The new report.
        known: The waypoints of the plan being followed (the last report's ``plan``).

    Returns:
        True for a new plan.
    """
    return report.current_wp is not None and report.current_wp not in known


def corrected_point(point: Point2, correction: RelativeEstimate | None) -> Point2:
    """A point the LV reported, moved by the relative-navigation correction.

    Args:
        point: ``(north, east)`` in the LV's reporting frame (m).
        correction: The correction to add, or ``None`` for none yet.

    Returns:
        The point in the FV's DR frame, as floats.
    """
    if correction is None:
        return (float(point[0]), float(point[1]))
    return (point[0] + correction.offset_north, point[1] + correction.offset_east)

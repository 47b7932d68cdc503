"""A formation's track: the LV's track moved abeam, turning where the moved legs meet.

A formation vehicle ``starboard_m`` to the right of the LV flies the LV's track
moved that far abeam. Its carrot is astern of the moved track's waypoint
(:func:`coopnav.planner.carrot.plan`), and it completes the moved track to it,
so each vehicle turns on its own line and none crosses another's.

Pure; points are ``(north, east)`` metres, angles radians from north toward east.
"""

from __future__ import annotations

import math

from coopnav.frames import unit_vector
from coopnav.messages import Point2

__all__ = ["formation_waypoint"]

# Starboard of a course from north toward east is the course turned a quarter turn clockwise.
_QUARTER_TURN_RAD = math.pi / 2.0
# The mitre of a turn is 1 / (1 + cos(turn)) of the offset along each normal: at most twice
# it, a 120 degree turn; past that the moved lines meet too far off to fly to.
_MITRE_LIMIT = 0.5


def formation_waypoint(lv_wp: Point2, lv_course: float, next_wp: Point2 | None, starboard_m: float) -> Point2:
    """The LV's waypoint on a formation vehicle's track: the LV's track moved ``starboard_m`` abeam.

    The moved track turns where the leg's moved line meets the next leg's (the mitre
    of the two offsets), so a vehicle inside a turn turns before the LV's waypoint and
    one outside after it, and neither crosses the LV's track or the other's. With no
    next leg known, or a turn so sharp that the lines meet more than twice the offset
    away (a turn of more than 120 degrees, such as a lawnmower's U-turn), it is the
    point abeam of the waypoint.

    Args:
        lv_wp: The LV's (corrected) waypoint (m).
        lv_course: The LV's course on the leg to it (rad).
        next_wp: The (corrected) waypoint after it, if known (m).
        starboard_m: The offset (m; negative: to port).

    Returns:
        The waypoint (``lv_wp`` itself for no offset).
    """
    if starboard_m == 0.0:
        return (float(lv_wp[0]), float(lv_wp[1]))
    n1 = unit_vector(lv_course + _QUARTER_TURN_RAD)
    mitre = (float(n1[0]), float(n1[1]))
    leg = None if next_wp is None else (next_wp[0] - lv_wp[0], next_wp[1] - lv_wp[1])
    if leg is not None and math.hypot(*leg) > 0.0:
        n2 = unit_vector(math.atan2(leg[1], leg[0]) + _QUARTER_TURN_RAD)
        denominator = 1.0 + float(n1[0] * n2[0] + n1[1] * n2[1])
        if denominator >= _MITRE_LIMIT:
            mitre = (float(n1[0] + n2[0]) / denominator, float(n1[1] + n2[1]) / denominator)
    return (float(lv_wp[0] + starboard_m * mitre[0]), float(lv_wp[1] + starboard_m * mitre[1]))

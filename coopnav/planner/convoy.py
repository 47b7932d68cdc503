"""Convoys and formations: the plan a follower reports so that its own followers can predict it.

A follower's carrot changes at every planning step, so a vehicle that
follows a follower cannot predict it from its carrot alone. What it can
predict is the follower's *slot*: the leader's waypoints moved by a fixed
offset in the frame of the leg that reaches each one (``astern_m`` back along
the leg, ``starboard_m`` to its right), in the follower's own DR frame (the
leader's waypoints as it believes them, its correction added). A follower in a
chain reports the waypoint it really steers to, and after it its slotted plan
(:mod:`coopnav.planner.relay`); a follower of it follows that plan exactly as
it would follow a leader's.

A formation is the same slot on followers of one leader: each follower's
carrot is its slotted waypoint (``FtlConfig.starboard_m`` abeam; the planner's
``d_offset`` still widens the astern part by the drift and the estimate's
uncertainty). Followers of one leader tell each other their plans in that
leader's frame (:func:`in_leader_frame`), so that each keeps clear of the others.

Pure: no state, no I/O. Points are ``(north, east)`` metres.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from coopnav import limits, validate
from coopnav.frames import course_of
from coopnav.messages import NavSample, Point2, RelativeEstimate, StatusReport
from coopnav.planner.carrot import carrot_waypoint
from coopnav.planner.ftl_leader import LeaderPlan
from coopnav.planner.lv_belief import corrected_point


@dataclass(frozen=True, slots=True)
class Slot:
    """A follower's place relative to the vehicle it follows, in the frame of that vehicle's leg.

    Attributes:
        astern_m: Distance back along the leg (m, >= 0).
        starboard_m: Distance to the right of the leg (m; negative: to port).
    """

    astern_m: float = 0.0
    starboard_m: float = 0.0

    def __post_init__(self) -> None:
        validate.non_negative("astern_m", self.astern_m, "m", limits.DISTANCE_M)
        validate.magnitude_at_most("starboard_m", self.starboard_m, limits.DISTANCE_M, "m")

    def place(self, point: Point2, course: float) -> Point2:
        """``point`` moved into the slot of a leg on ``course`` (rad): the carrot's geometry."""
        return carrot_waypoint(point, course, self.astern_m, self.starboard_m)


def slotted_plan(report: StatusReport, correction: RelativeEstimate | None, slot: Slot) -> LeaderPlan:
    """The plan a follower in ``slot`` reports: its leader's reported plan, corrected and moved into the slot.

    The current waypoint is moved in the frame of the leader's reported course
    (the leg it is flying); the next one in the frame of the leg from the
    current waypoint to it. The leg into the current waypoint starts at the
    leader's corrected position, moved likewise, so the reported course is
    the slotted leg's.

    Args:
        report: The leader's latest report (or the follower's prediction of it).
        correction: The follower's correction of the leader's DR frame, if any.
        slot: The follower's slot.

    Returns:
        The slotted plan, at the leader's planned speed.
    """
    here = slot.place(corrected_point((report.north, report.east), correction), report.course)
    if report.current_wp is None:
        return LeaderPlan(here, None, None, report.speed)
    current = corrected_point(report.current_wp, correction)
    slotted_current = slot.place(current, report.course)
    slotted_next = None
    if report.next_wp is not None:
        nxt = corrected_point(report.next_wp, correction)
        leg = (nxt[0] - current[0], nxt[1] - current[1])
        course = float(course_of(leg)) if math.hypot(*leg) > 0.0 else report.course
        slotted_next = slot.place(nxt, course)
    return LeaderPlan(here, slotted_current, slotted_next, report.speed)


def in_leader_frame(
    nav: NavSample, plan: LeaderPlan, correction: RelativeEstimate | None
) -> tuple[NavSample, LeaderPlan]:
    """A follower's DR sample and plan moved into its leader's DR frame, the correction taken off.

    The followers of one leader each estimate that leader's frame relative to their
    own, so a plan told in it is one every other follower can move into its own
    frame with its own correction (:mod:`coopnav.planner.neighbours`).

    Args:
        nav: The follower's DR sample.
        plan: Its plan (in its own DR frame).
        correction: Its correction of the leader's frame (``None``: the frames are taken as one).

    Returns:
        The sample and the plan in the leader's frame.
    """
    if correction is None:
        return nav, plan
    dn, de = correction.offset_north, correction.offset_east

    def back(p: Point2 | None) -> Point2 | None:
        return None if p is None else (p[0] - dn, p[1] - de)

    moved = LeaderPlan(back(plan.previous_wp), back(plan.current_wp), back(plan.next_wp), plan.speed)
    return dataclasses.replace(nav, north=nav.north - dn, east=nav.east - de), moved

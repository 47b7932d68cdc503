"""The planner's safety rules: the FV's speed limits, the gap it keeps, the clearance of its waypoints.

Not in the thesis's equations but implied by its ``d_min``: never command a
point within ``d_min`` (plus a margin) of the estimated LV position, and never
close on the LV faster than the gap allows. Both assume the FV is astern of the
LV. When it is not (after a loiter or a held position at the end of a line the
LV then flies down, or when lost reports let it run ahead), the LV comes up from
behind: slowing down, or steering for a point on the LV's track ahead of it,
lets the LV run into the FV. So a point in the LV's way (ahead of it on its leg,
within the clearance of its track) is moved off the track to the FV's side, and
an FV in the LV's way leaves it forward at full speed (:func:`way_speed`). Pure
functions; points are ``(north, east)`` metres.
"""

from __future__ import annotations

import math

from coopnav.frames import unit_vector, wrap_scalar
from coopnav.messages import Point2
from coopnav.planner.ftl_config import FtlConfig

# The fallback push goes astern of the LV, opposite its course.
_ASTERN_RAD = math.pi
# Vectors shorter than this carry no usable direction (float noise around a
# coincident pair of points), so the safety rule falls back to another one.
_COINCIDENT_M = 1e-9
# Fallback push direction when the proposed point, the FV and the LV estimate
# all coincide and no LV course is known: due south (course pi). Any fixed
# direction works; a fixed one keeps the planner deterministic.
_FALLBACK_PUSH_COURSE_RAD = math.pi
# Starboard of a course is a quarter turn clockwise (angles grow from north toward east).
_STARBOARD_RAD = math.pi / 2.0


def clamp_speed(cfg: FtlConfig, speed: float) -> float:
    """Clamp a speed to the FV's limits.

    Args:
        cfg: Planner settings (the speed limits).
        speed: The wanted speed (m/s).

    Returns:
        The speed within ``[fv_min_speed_mps, fv_max_speed_mps]``.
    """
    return min(cfg.fv_max_speed_mps, max(cfg.fv_min_speed_mps, float(speed)))


def lv_frame(point: Point2, lv_estimate: Point2, lv_course: float) -> tuple[float, float]:
    """A point's ``(ahead, starboard)`` coordinates from the LV estimate along the LV's course (m)."""
    u = unit_vector(lv_course)
    s = unit_vector(lv_course + _STARBOARD_RAD)
    dn, de = point[0] - lv_estimate[0], point[1] - lv_estimate[1]
    return (float(dn * u[0] + de * u[1]), float(dn * s[0] + de * s[1]))


def in_lv_way(cfg: FtlConfig, point: Point2, lv_estimate: Point2, lv_course: float, lv_wp: Point2) -> bool:
    """Whether a point lies in the LV's way: ahead of it on its leg, within the clearance of its track.

    The LV sweeps its track from where it is to its waypoint; a point ahead of
    the LV, short of that waypoint plus the clearance, and nearer the track than
    ``cfg.clearance_m`` is one the LV will run over.

    Args:
        cfg: Planner settings (the clearance).
        point: The point (m).
        lv_estimate: The estimated LV position (m).
        lv_course: The LV's course (rad).
        lv_wp: The waypoint the LV flies to (m).

    Returns:
        True if the LV will pass within the clearance of the point.
    """
    ahead, side = lv_frame(point, lv_estimate, lv_course)
    reach = max(lv_frame(lv_wp, lv_estimate, lv_course)[0], 0.0) + cfg.clearance_m
    return 0.0 < ahead < reach and abs(side) < cfg.clearance_m


def way_speed(
    cfg: FtlConfig, speed: float, fv_position: Point2, waypoint: Point2, lv_estimate: Point2, lv_course: float,
    lv_wp: Point2,
) -> float:  # fmt: skip
    """The speed of an FV in the LV's way (:func:`in_lv_way`): full speed while it leaves forward.

    Ahead of the LV, slowing down (the gap rule near the LV, a hold, a loiter)
    lets the LV run into the FV; running on at full speed toward a waypoint
    further ahead keeps the FV ahead while it moves off the track. An FV whose
    waypoint lies behind it, or one out of the way, keeps ``speed``: it passes
    the LV slowly, or follows as planned.

    Args:
        cfg: Planner settings.
        speed: The planned speed (m/s).
        fv_position: The FV's position (m).
        waypoint: Its commanded waypoint (m).
        lv_estimate: The estimated LV position (m).
        lv_course: The LV's course (rad).
        lv_wp: The LV's waypoint (m).

    Returns:
        The speed to command (m/s).
    """
    if not in_lv_way(cfg, fv_position, lv_estimate, lv_course, lv_wp):
        return speed
    if lv_frame(waypoint, lv_estimate, lv_course)[0] <= lv_frame(fv_position, lv_estimate, lv_course)[0]:
        return speed
    return cfg.fv_max_speed_mps


def gap_limited_speed(
    cfg: FtlConfig, speed: float, fv_position: Point2, lv_estimate: Point2, lv_speed: float, d_offset: float
) -> float:
    """Cap a planned speed so the FV closes on the LV estimate no nearer than ``d_offset + safety_margin_m``.

    ``min(speed, lv_speed + gap_gain_per_s * (|fv - lv| - d_offset - safety_margin_m))``, then
    clamped to the FV's limits: within ``d_offset`` of the LV the FV slows
    below the LV's speed and the gap opens again (an FV in the LV's way is
    the exception: :func:`way_speed`).

    Args:
        cfg: Planner settings.
        speed: The planned speed (m/s).
        fv_position: The FV's position (m).
        lv_estimate: The (corrected) LV position (m).
        lv_speed: The LV's speed (m/s).
        d_offset: The wanted distance (m).

    Returns:
        The speed to command (m/s).
    """
    if cfg.gap_gain_per_s > 0.0:
        distance = math.hypot(fv_position[0] - lv_estimate[0], fv_position[1] - lv_estimate[1])
        gap = distance - d_offset - cfg.safety_margin_m
        speed = min(speed, lv_speed + cfg.gap_gain_per_s * gap)
    return clamp_speed(cfg, speed)


def _direction(vector: Point2) -> tuple[float, float] | None:
    """The unit vector along ``vector``, or ``None`` if it is too short to have a direction."""
    length = math.hypot(vector[0], vector[1])
    if length < _COINCIDENT_M:
        return None
    return (vector[0] / length, vector[1] / length)


def safe_waypoint(
    cfg: FtlConfig,
    proposed: Point2,
    fv_position: Point2,
    lv_estimate: Point2,
    *,
    lv_course: float | None = None,
    lv_wp: Point2 | None = None,
    leave: bool = True,
) -> tuple[Point2, bool]:
    """The safety rule: no commanded point within ``d_min + margin`` of the LV estimate, nor, ahead, in its way.

    A point far enough away is returned unchanged. A point too close is moved
    radially away from the LV estimate to exactly ``cfg.clearance_m``. An FV
    already inside ``d_min`` of the LV estimate whose way to the point would close
    on it further (at its minimum speed it cannot fall back: the gap rule has
    nothing left to give) steers straight away from the LV instead, to the
    clearance plus the turn radius: the longer way round, opening the gap at once.
    (Inside the clearance but beyond ``d_min`` is where a follower normally flies:
    its carrot is ``d_offset >= d_min`` astern.) When
    the point has no direction from the LV (it coincides with the estimate),
    the push goes toward the FV's side, along ``fv - lv``; if the FV coincides
    too, astern of the LV (``lv_course + pi``) or, with no course, due south.

    With the LV's course and waypoint, an FV ahead of the LV (short of its
    waypoint plus the clearance) must not cross the LV's track ahead of it: a
    point not on the FV's side of the track, at least the clearance from it,
    is moved to the clearance plus the turn radius (``safety_margin_m``) on the
    FV's side (starboard if the FV is on the track), so the FV lets the LV pass
    and falls in astern of it. The turn radius beyond the clearance takes the FV
    out of the LV's way (:func:`in_lv_way`, ``clearance_m`` wide): guidance closes
    on a line to a far point only asymptotically, so an FV sent to the way's edge
    itself stays inside it, at :func:`way_speed`'s full speed, and runs ahead of
    the LV for the whole leg instead of letting it pass. An FV in the LV's way
    steers for a point the clearance ahead of where it is: it leaves the track
    forward and sideways, running with the LV rather than across its bow, and
    within about a clearance of its run, not over the whole way to a carrot far
    ahead (which it would fly at full speed, still in the way).

    Args:
        cfg: Planner settings (``d_min_m``, ``safety_margin_m``).
        proposed: The proposed FV waypoint (m).
        fv_position: The FV's position (m).
        lv_estimate: The estimated LV position (m).
        lv_course: The LV's course (rad), for the last-resort push direction and the way test.
        lv_wp: The LV's waypoint (m), for the way test.
        leave: Whether an FV inside ``d_min``, closing, steers straight away (the
            vehicle it follows, ahead of it); ``False`` for a neighbour abeam, which it flies
            past (:func:`~coopnav.planner.neighbours.clear_of`).

    Returns:
        The safe point and whether it was moved.
    """
    point, moved = _clear_of_lv(cfg, proposed, fv_position, lv_estimate, lv_course, leave)
    if lv_course is None or lv_wp is None:
        return point, moved
    fv_ahead, fv_side = lv_frame(fv_position, lv_estimate, lv_course)
    reach = max(lv_frame(lv_wp, lv_estimate, lv_course)[0], 0.0) + cfg.clearance_m
    ahead, side = lv_frame(point, lv_estimate, lv_course)
    if not 0.0 < fv_ahead < reach or ahead >= reach:
        return point, moved  # astern of the LV (the gap rule keeps the FV from overtaking), or past its turn
    clearance = cfg.clearance_m
    own_side = -1.0 if fv_side < 0.0 else 1.0
    if side * own_side >= clearance:
        return point, moved  # on the FV's side of the LV's track, clear of it: no crossing ahead of the LV
    if abs(fv_side) < clearance:  # in the LV's way itself: leave it forward and sideways, at once
        ahead = fv_ahead + clearance
    u, s = unit_vector(lv_course), unit_vector(lv_course + _STARBOARD_RAD)
    side = own_side * (clearance + cfg.safety_margin_m)
    north, east = lv_estimate[0] + ahead * u[0] + side * s[0], lv_estimate[1] + ahead * u[1] + side * s[1]
    return (float(north), float(east)), True


def _clear_of_lv(
    cfg: FtlConfig, proposed: Point2, fv_position: Point2, lv_estimate: Point2, lv_course: float | None, leave: bool
) -> tuple[Point2, bool]:
    """The radial rule of :func:`safe_waypoint`."""
    clearance = cfg.clearance_m
    own = (fv_position[0] - lv_estimate[0], fv_position[1] - lv_estimate[1])
    out = _direction(own) if leave and math.hypot(*own) < cfg.d_min_m else None
    to_point = (proposed[0] - fv_position[0], proposed[1] - fv_position[1])
    if out is not None and to_point[0] * out[0] + to_point[1] * out[1] < 0.0:
        # Inside d_min, on a way that closes further: leave straight away from the LV, to the
        # turn radius beyond the clearance (a point on the edge is only ever closed on, never crossed).
        reach = clearance + cfg.safety_margin_m
        return (float(lv_estimate[0] + reach * out[0]), float(lv_estimate[1] + reach * out[1])), True
    away = (proposed[0] - lv_estimate[0], proposed[1] - lv_estimate[1])
    if math.hypot(*away) >= clearance:
        return (float(proposed[0]), float(proposed[1])), False
    direction = _direction(away) or _direction((fv_position[0] - lv_estimate[0], fv_position[1] - lv_estimate[1]))
    if direction is None:
        push = _FALLBACK_PUSH_COURSE_RAD if lv_course is None else wrap_scalar(lv_course + _ASTERN_RAD)
        u = unit_vector(push)
        direction = (float(u[0]), float(u[1]))
    point = (lv_estimate[0] + clearance * direction[0], lv_estimate[1] + clearance * direction[1])
    return (float(point[0]), float(point[1])), True

"""The planner's safety rules: the FV's speed limits, the gap it keeps, the clearance of its waypoints.

Not in the thesis's equations but implied by its ``d_min``: never command a
point within ``d_min`` (plus a margin) of the estimated LV position, and never
close on the LV faster than the gap allows. Pure functions; points are
``(north, east)`` metres.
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


def clamp_speed(cfg: FtlConfig, speed: float) -> float:
    """Clamp a speed to the FV's limits.

    Args:
        cfg: Planner settings (the speed limits).
        speed: The wanted speed (m/s).

    Returns:
        The speed within ``[fv_min_speed_mps, fv_max_speed_mps]``.
    """
    return min(cfg.fv_max_speed_mps, max(cfg.fv_min_speed_mps, float(speed)))


def gap_limited_speed(
    cfg: FtlConfig, speed: float, fv_position: Point2, lv_estimate: Point2, lv_speed: float, d_offset: float
) -> float:
    """Cap a planned speed so the FV closes on the LV estimate no nearer than ``d_offset + safety_margin_m``.

    ``min(speed, lv_speed + gap_gain_per_s * (|fv - lv| - d_offset - safety_margin_m))``, then
    clamped to the FV's limits: within ``d_offset`` of the LV the FV slows
    below the LV's speed and the gap opens again.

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
) -> tuple[Point2, bool]:
    """The safety rule: never command a point within ``d_min + margin`` of the LV estimate.

    A point far enough away is returned unchanged. A point too close is moved
    radially away from the LV estimate to exactly ``cfg.clearance_m``. When
    the point has no direction from the LV (it coincides with the estimate),
    the push goes toward the FV's side, along ``fv - lv``; if the FV coincides
    too, astern of the LV (``lv_course + pi``) or, with no course, due south.

    Args:
        cfg: Planner settings (``d_min_m``, ``safety_margin_m``).
        proposed: The proposed FV waypoint (m).
        fv_position: The FV's position (m).
        lv_estimate: The estimated LV position (m).
        lv_course: The LV's course (rad), for the last-resort push direction.

    Returns:
        The safe point and whether it was moved.
    """
    clearance = cfg.clearance_m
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

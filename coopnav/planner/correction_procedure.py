"""The FV's correction procedure (thesis Fig. 59): the range check that starts it and the test points it flies.

Pure functions on ``(north, east)`` points in the FV's DR frame; the state
machine that sequences them is :class:`~coopnav.planner.ftl_follower.FtlFollower`.
"""

from __future__ import annotations

import math

from coopnav.frames import rotate
from coopnav.messages import NavSample, Point2
from coopnav.models import horizontal_range
from coopnav.planner.ftl_config import FtlConfig


def range_check_error(own: NavSample, lv: Point2, lv_depth: float, range_m: float) -> float:
    """How far a measured range disagrees with the LV's estimated position (m, measured minus predicted).

    Args:
        own: The FV's navigation sample at the range.
        lv: The LV's corrected, predicted position (m).
        lv_depth: The LV's depth (m), to take the slant range to horizontal.
        range_m: The measured slant range (m).

    Returns:
        The horizontal range measured minus the one the estimate predicts (m).
    """
    predicted = math.dist((own.north, own.east), lv)
    measured = float(horizontal_range(range_m, own.depth - lv_depth).range_m)
    return measured - predicted


def tp_position(offset_lv: Point2, lv: Point2, lv_course: float) -> Point2:
    """A test point: its offset in the LV's frame, rotated by the LV's course, from the LV's position.

    Args:
        offset_lv: The TP in the LV frame (m).
        lv: The LV's corrected, predicted position (m).
        lv_course: The LV's course (rad).

    Returns:
        The TP in the FV's DR frame (m).
    """
    offset = rotate(offset_lv, lv_course)
    return (lv[0] + float(offset[0]), lv[1] + float(offset[1]))


def tp_speed(cfg: FtlConfig, ranging: bool, lv_speed: float) -> float:
    """The FV's speed at a TP: flat out to reach it, then the LV's speed (within the FV's limits) while ranging.

    Args:
        cfg: Planner settings (the FV's speed limits).
        ranging: Whether the FV has reached the TP and waits for its range.
        lv_speed: The LV's speed (m/s).

    Returns:
        The speed (m/s).
    """
    if not ranging:
        return cfg.fv_max_speed_mps
    return min(max(lv_speed, cfg.fv_min_speed_mps), cfg.fv_max_speed_mps)

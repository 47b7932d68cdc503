"""Follow-the-leader planning (thesis Chapter VI and Appendix C): pure, no I/O.

The carrot, speed, safety and loiter functions, and the FV's Fig. 59 state machine.
"""

from coopnav.planner.carrot import (
    FtlCommand,
    FtlConfig,
    carrot_waypoint,
    clamp_speed,
    fv_speed,
    offset_distance,
    plan,
    safe_waypoint,
)
from coopnav.planner.ftl_follower import FollowerAction, FollowerConfig, FollowerState, FtlFollower
from coopnav.planner.loiter import (
    LOITER_HALF_WIDTH_M,
    LOITER_SPEED_MPS,
    LoiterBox,
    loiter_box,
    next_loiter_point,
)

__all__ = [
    "LOITER_HALF_WIDTH_M",
    "LOITER_SPEED_MPS",
    "FollowerAction",
    "FollowerConfig",
    "FollowerState",
    "FtlCommand",
    "FtlConfig",
    "FtlFollower",
    "LoiterBox",
    "carrot_waypoint",
    "clamp_speed",
    "fv_speed",
    "loiter_box",
    "next_loiter_point",
    "offset_distance",
    "plan",
    "safe_waypoint",
]

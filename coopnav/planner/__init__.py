"""Follow-the-leader planning (thesis Chapter VI and Appendix C): pure functions, no state."""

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
    "FtlCommand",
    "FtlConfig",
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

"""Follow-the-leader planning (thesis Chapter VI and Appendix C): pure, no I/O.

The carrot and speed equations, the safety rules, the loiter box, what the FV
believes of the LV between reports, and the FV's (Fig. 59) and LV's (Fig. 60)
state machines.
"""

from coopnav.planner.carrot import (
    FtlCommand,
    carrot_waypoint,
    fv_speed,
    largest_sigma,
    offset_distance,
    plan,
    sigma_along,
    uncertainty_allowance,
)
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.ftl_follower import FtlFollower
from coopnav.planner.ftl_follower_config import FollowerAction, FollowerState, FtlFollowerConfig
from coopnav.planner.ftl_leader import FtlLeader, LeaderAction, LeaderPlan
from coopnav.planner.loiter import (
    LOITER_HALF_WIDTH_M,
    LOITER_SPEED_MPS,
    LoiterBox,
    loiter_box,
    next_loiter_point,
)
from coopnav.planner.lv_belief import is_retask, predict_report
from coopnav.planner.safety import clamp_speed, gap_limited_speed, safe_waypoint

__all__ = [
    "LOITER_HALF_WIDTH_M",
    "LOITER_SPEED_MPS",
    "FollowerAction",
    "FollowerState",
    "FtlCommand",
    "FtlConfig",
    "FtlFollower",
    "FtlFollowerConfig",
    "FtlLeader",
    "LeaderAction",
    "LeaderPlan",
    "LoiterBox",
    "carrot_waypoint",
    "clamp_speed",
    "fv_speed",
    "gap_limited_speed",
    "is_retask",
    "largest_sigma",
    "loiter_box",
    "next_loiter_point",
    "offset_distance",
    "plan",
    "predict_report",
    "safe_waypoint",
    "sigma_along",
    "uncertainty_allowance",
]

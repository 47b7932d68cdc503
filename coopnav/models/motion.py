"""Dead reckoning forward: where a vehicle is after holding its heading and speed.

The one extrapolation every consumer of a DR pose or a status report uses: the
estimators' DR tracks past their last sample, the FV placing test points from
the LV's last report, and the planner's LV estimate.
"""

from __future__ import annotations

import math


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

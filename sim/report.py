"""The thesis workbench's per-vehicle report (Ch. VII.B.4), as CSV rows.

One row per vehicle per log period: time, true and DR position, true course,
the commanded waypoint and speed, the behaviour's state and the channel's
state (``idle``, ``busy`` or ``dead_zone``).
"""

from __future__ import annotations

import math
from collections import defaultdict

from sim.engine import Simulation

COLUMNS = (
    "t_s", "north_m", "east_m", "course_deg", "dr_north_m", "dr_east_m", "waypoint_north_m",
    "waypoint_east_m", "speed_cmd_mps", "status", "comms",
)  # fmt: skip


class ReportCollector:
    """Collects report rows at every log tick (pass :meth:`tick` as the engine's ``on_log_tick``)."""

    def __init__(self) -> None:
        """Start with no rows."""
        self.rows: defaultdict[str, list[dict[str, object]]] = defaultdict(list)

    def tick(self, sim: Simulation) -> None:
        """Add one row per vehicle for the current time.

        Args:
            sim: The running simulation.
        """
        comms = sim.channel.state(sim.t)
        for v in sim.vehicles:
            s, wp = v.state, v.command.waypoint
            row = (
                round(sim.t, 6), s.north, s.east, math.degrees(s.heading) % 360.0, v.dr.north, v.dr.east,
                wp[0], wp[1], v.command.speed, v.behaviour.state, comms,
            )  # fmt: skip
            self.rows[v.cfg.name].append(dict(zip(COLUMNS, row, strict=True)))

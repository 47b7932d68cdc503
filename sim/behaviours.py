"""Onboard behaviours: what each vehicle decides from what it really receives.

A behaviour sees only its own DR solution, the messages that made it through
the acoustic channel, and its own range results; it talks to the others only
through its modem. Every control tick it returns a :class:`Command` (a
waypoint and a speed), which the vehicle's guidance flies on its DR position.
The follow-the-leader behaviour of a later release plugs in here; the two
below are the leader and the thesis's scripted test-point follower
(:mod:`sim.tp_follower`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from coopnav.messages import Message, NavSample, StatusReport, StatusRequest
from coopnav.planner.ftl_leader import FtlLeader, LeaderPlan
from sim.acoustics import Delivery
from sim.guidance import GuidanceParams, WaypointFollower
from sim.missions import Mission

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Command:
    """What a behaviour asks of its vehicle.

    Attributes:
        waypoint: The point to steer to ``(north, east)`` in the vehicle's DR frame.
        speed: Speed through the water (m/s).
        track_from: Start of the track line to follow to ``waypoint`` (line of
            sight along it); ``None`` steers straight at the waypoint.
    """

    waypoint: Point
    speed: float
    track_from: Point | None = None


class Modem(Protocol):
    """A vehicle's own modem driver."""

    def request_status(self, dst: str) -> bool:
        """Ask ``dst`` for a status report; False if the modem's queue is full."""
        ...

    def request_range(self, dst: str) -> bool:
        """Start a TWTT ranging cycle to ``dst``; False if the queue is full."""
        ...

    def send_status(self, report: StatusReport, dst: str) -> bool:
        """Send a status report to ``dst``; False if the queue is full."""
        ...


class Behaviour(Protocol):
    """The onboard decision loop of one vehicle.

    Attributes:
        state: A short name of what the behaviour is doing (for reports).
        outputs: Records it produced for the mission log (e.g. estimates); the
            engine drains the list after every update.
    """

    state: str
    outputs: list[Message]

    def update(self, t: float, nav: NavSample, inbox: Sequence[Delivery], modem: Modem) -> Command:
        """Decide, given the new DR sample and what arrived since the last tick.

        Args:
            t: Time (s).
            nav: The vehicle's own DR solution.
            inbox: Messages delivered since the last update.
            modem: The vehicle's modem.

        Returns:
            The command to fly until the next update.
        """
        ...


class LeaderBehaviour:
    """The LV: flies its mission; its modem logic is :class:`coopnav.planner.FtlLeader` (Fig. 60).

    Arrival is judged on the LV's own DR position (it does not know better).
    It answers status requests and, when it moves on to a new waypoint, sends
    an unasked report to each follower. After the last waypoint it stops there.
    """

    def __init__(
        self,
        name: str,
        mission: Mission,
        followers: Sequence[str],
        arrival_radius_m: float,
        *,
        report_on_waypoint_change: bool = True,
    ) -> None:
        """Create the behaviour.

        Args:
            name: The LV's name.
            mission: The mission to fly.
            followers: Vehicles told of every waypoint change.
            arrival_radius_m: Arrival radius for waypoints.
            report_on_waypoint_change: Send those unasked reports.
        """
        self.name = name
        self.mission = mission
        self.arrival_radius_m = arrival_radius_m
        self.logic = FtlLeader(name, followers, report_on_waypoint_change=report_on_waypoint_change)
        self.legs_completed = 0
        self.state = "transit"
        self.outputs: list[Message] = []
        # Made at the first update: the first leg starts wherever the LV then is.
        self._follower: WaypointFollower | None = None

    @property
    def target(self) -> int:
        """Index of the mission waypoint being flown to."""
        return 0 if self._follower is None else self._follower.index

    def _wp(self, i: int) -> Point | None:
        wps = self.mission.waypoints
        return (wps[i].north, wps[i].east) if 0 <= i < len(wps) else None

    def plan(self) -> LeaderPlan:
        """Where the LV is in its mission."""
        wps = self.mission.waypoints
        prev = None if self._follower is None else self._follower.prev_wp
        speed = wps[min(self.target, len(wps) - 1)].speed
        return LeaderPlan(prev, self._wp(self.target), self._wp(self.target + 1), speed)

    def update(self, t: float, nav: NavSample, inbox: Sequence[Delivery], modem: Modem) -> Command:
        """Advance along the mission and serve the modem.

        Args:
            t: Time (s).
            nav: The LV's DR sample.
            inbox: Delivered messages.
            modem: The LV's modem.

        Returns:
            The command.
        """
        if self._follower is None:
            wps = [(w.north, w.east) for w in self.mission.waypoints]
            self._follower = WaypointFollower(wps, GuidanceParams(arrival_radius_m=self.arrival_radius_m),
                                              (nav.north, nav.east))  # fmt: skip
        self._follower.advance(nav.north, nav.east)
        # The leg from the start to waypoint 0 is no mission leg; reaching waypoint k >= 1 ends leg k.
        self.legs_completed = max(self.target - 1, 0)
        requests = [m for m in inbox if isinstance(m, StatusRequest)]
        action = self.logic.step(t, nav, self.plan(), requests)
        self.state = action.state
        for dst, report in action.reports:
            modem.send_status(report, dst)
        wp = self._wp(self.target)
        if wp is None:
            return Command(self._follower.prev_wp, 0.0, None)
        prev = self._follower.prev_wp
        return Command(wp, self.mission.waypoints[self.target].speed, prev if prev != wp else None)

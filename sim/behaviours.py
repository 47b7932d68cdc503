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

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from coopnav.frames import course_of
from coopnav.messages import Message, NavSample, StatusReport, StatusRequest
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
    """The LV: flies its mission, answers status requests, reports waypoint changes.

    Arrival is judged on the LV's own DR position (it does not know better).
    When it moves on to a new waypoint it sends an unasked status report to
    each follower, as the thesis's Fig. 60 has it. After the last waypoint it
    stops there.
    """

    def __init__(self, name: str, mission: Mission, followers: Sequence[str], arrival_radius_m: float) -> None:
        """Create the behaviour.

        Args:
            name: The LV's name.
            mission: The mission to fly.
            followers: Vehicles told of every waypoint change.
            arrival_radius_m: Arrival radius for waypoints.
        """
        self.name = name
        self.mission = mission
        self.followers = tuple(followers)
        self.arrival_radius_m = arrival_radius_m
        self.legs_completed = 0
        self.state = "transit"
        self.outputs: list[Message] = []
        # Made at the first update: the first leg starts wherever the LV then is.
        self._follower: WaypointFollower | None = None

    @property
    def target(self) -> int:
        """Index of the mission waypoint being flown to."""
        return 0 if self._follower is None else self._follower.index

    @property
    def _prev(self) -> Point | None:
        return None if self._follower is None else self._follower.prev_wp

    def _wp(self, i: int) -> Point | None:
        wps = self.mission.waypoints
        return (wps[i].north, wps[i].east) if 0 <= i < len(wps) else None

    def report(self, nav: NavSample, t: float) -> StatusReport:
        """The status report the LV would send now (its DR state and plan).

        Args:
            nav: The LV's DR sample.
            t: Time (s).

        Returns:
            The report; its course is the course of the track being flown.
        """
        wp, nxt = self._wp(self.target), self._wp(self.target + 1)
        course = nav.heading
        if wp is not None and self._prev is not None and wp != self._prev:
            course = float(course_of((wp[0] - self._prev[0], wp[1] - self._prev[1])))
        speed = self.mission.waypoints[min(self.target, len(self.mission.waypoints) - 1)].speed
        if self.state == "done":
            speed = 0.0
        return StatusReport(t, t, self.name, nav.north, nav.east, nav.depth, course, speed, wp, nxt)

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
        changed = self._follower.advance(nav.north, nav.east) > 0
        # The leg from the start to waypoint 0 is no mission leg; reaching waypoint k >= 1 ends leg k.
        self.legs_completed = max(self.target - 1, 0)
        if self._follower.done:
            self.state = "done"
        for msg in inbox:
            if isinstance(msg, StatusRequest) and msg.dst == self.name:
                modem.send_status(self.report(nav, t), msg.src)
        if changed:
            for follower in self.followers:
                modem.send_status(self.report(nav, t), follower)
        wp = self._wp(self.target)
        if wp is None:
            last = self._follower.prev_wp
            return Command(last, 0.0, None)
        speed = self.mission.waypoints[self.target].speed
        return Command(wp, speed, self._prev if self._prev != wp else None)


def dist(a: Point, b: Point) -> float:
    """Horizontal distance between two points (m)."""
    return math.hypot(a[0] - b[0], a[1] - b[1])

"""The leader's (LV's) follow-the-leader logic: thesis Fig. 60 as a state machine.

The LV flies its own mission; FTL asks little of it. :class:`FtlLeader` is
pure: each :meth:`FtlLeader.step` takes the LV's navigation sample, where it
is in its plan, and the status requests received, and returns the reports to
send. Events:

* a status request from a follower -> answer it with a report;
* a waypoint change (the mission's start, the LV moving on to its next
  waypoint, or a retasking to a new one) -> an unasked report to every
  follower, so that no follower needs to poll (``report_on_waypoint_change``;
  off, the followers learn of a turn only by asking);
* the mission's end -> state ``done``, reports give speed 0 and no waypoint.

A request answered in the same step as a waypoint change is answered once:
the unasked report already carries the new plan.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from coopnav.errors import ConfigError, MessageError
from coopnav.frames import course_of
from coopnav.messages import NavSample, Point2, StatusReport, StatusRequest

LeaderState = Literal["transit", "done"]


@dataclass(frozen=True, slots=True)
class LeaderPlan:
    """Where the LV is in its mission.

    Attributes:
        previous_wp: The waypoint (or start point) the current leg starts from.
        current_wp: The waypoint being flown to (``None`` after the last one).
        next_wp: The one after it (``None`` if there is none).
        speed: The planned speed on the current leg (m/s).
    """

    previous_wp: Point2 | None
    current_wp: Point2 | None
    next_wp: Point2 | None
    speed: float

    def course(self, fallback: float) -> float:
        """The course of the leg being flown (rad), or ``fallback`` without a leg."""
        a, b = self.previous_wp, self.current_wp
        if a is None or b is None or math.hypot(b[0] - a[0], b[1] - a[1]) == 0.0:
            return fallback
        return float(course_of((b[0] - a[0], b[1] - a[1])))


@dataclass(frozen=True, slots=True)
class LeaderAction:
    """What the LV sends on one step.

    Attributes:
        reports: ``(recipient, report)`` pairs, answers first.
        state: The LV's state after the step.
    """

    reports: tuple[tuple[str, StatusReport], ...]
    state: LeaderState


class FtlLeader:
    """The LV's event-driven FTL logic (see the module docstring).

    Attributes:
        name: The LV's vehicle name.
        followers: Vehicles told of every waypoint change.
        report_on_waypoint_change: Send the unasked reports.
        state: ``"transit"`` or ``"done"``.
        answered: Status requests answered.
        unasked: Unasked reports sent (one per follower per change).
    """

    def __init__(self, name: str, followers: Sequence[str], *, report_on_waypoint_change: bool = True) -> None:
        """Create the logic.

        Args:
            name: The LV's name.
            followers: The followers.
            report_on_waypoint_change: Tell the followers of every waypoint change.

        Raises:
            ConfigError: If the name is empty or the LV is among its followers.
        """
        if not name:
            raise ConfigError("name='' : name the leader")
        if name in followers:
            raise ConfigError(f"followers={tuple(followers)!r} include the leader {name!r}; it cannot follow itself")
        self.name = name
        self.followers = tuple(followers)
        self.report_on_waypoint_change = report_on_waypoint_change
        self.state: LeaderState = "transit"
        self.answered = 0
        self.unasked = 0
        self._last_wp: Point2 | None = None
        self._started = False

    def report(self, t: float, nav: NavSample, plan: LeaderPlan) -> StatusReport:
        """The report the LV sends now: its DR state and its plan.

        Args:
            t: Send time (s).
            nav: The LV's DR sample.
            plan: Where it is in its mission.

        Returns:
            The report (course: the leg's course; speed 0 once done).
        """
        speed = 0.0 if plan.current_wp is None else plan.speed
        course = plan.course(nav.heading)
        return StatusReport(t, t, self.name, nav.north, nav.east, nav.depth, course, speed,
                            plan.current_wp, plan.next_wp)  # fmt: skip

    def step(self, t: float, nav: NavSample, plan: LeaderPlan, requests: Sequence[StatusRequest]) -> LeaderAction:
        """Serve one control tick.

        Args:
            t: Time (s).
            nav: The LV's DR sample.
            plan: Where it is in its mission now.
            requests: Status requests delivered since the last step.

        Returns:
            The reports to send.

        Raises:
            MessageError: If the sample is not the LV's.
        """
        self._check(nav)  # before the change is noted, so a refused tick leaves the state alone
        changed = not self._started or plan.current_wp != self._last_wp
        self._started, self._last_wp = True, plan.current_wp
        return self.serve(t, nav, plan, requests, changed=changed)

    def serve(
        self, t: float, nav: NavSample, plan: LeaderPlan, requests: Sequence[StatusRequest], *, changed: bool
    ) -> LeaderAction:
        """Serve one control tick with the plan's change decided by the caller.

        :meth:`step` calls it with "the current waypoint changed"; a follower that
        relays its own plan (:class:`~coopnav.planner.relay.FollowerRelay`) decides
        by how far its followers' prediction of it has drifted.

        Args:
            t: Time (s).
            nav: The vehicle's DR sample.
            plan: Where it is in its plan now.
            requests: Status requests delivered since the last step.
            changed: Tell every follower (unasked) of the plan now.

        Returns:
            The reports to send.

        Raises:
            MessageError: If the sample is not this vehicle's.
        """
        self._check(nav)
        self.state = "done" if plan.current_wp is None else "transit"
        out: list[tuple[str, StatusReport]] = []
        told: set[str] = set()
        if changed and self.report_on_waypoint_change:
            told = set(self.followers)
        for req in requests:
            if req.dst == self.name and req.src not in told:
                out.append((req.src, self.report(t, nav, plan)))
                told.add(req.src)
                self.answered += 1
        if changed and self.report_on_waypoint_change:
            for follower in self.followers:
                out.append((follower, self.report(t, nav, plan)))
                self.unasked += 1
        return LeaderAction(tuple(out), self.state)

    def _check(self, nav: NavSample) -> None:
        if nav.vehicle != self.name:
            raise MessageError(f"NavSample.vehicle={nav.vehicle!r} is not this leader {self.name!r}")

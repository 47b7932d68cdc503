"""The follower's (FV's) follow-the-leader behaviour: thesis Fig. 59 as a state machine.

:class:`FtlFollower` is event driven and pure: each :meth:`FtlFollower.step`
takes the FV's navigation sample, any newly received LV status report and the
current relative-navigation correction, and returns a :class:`FollowerAction`
(waypoint, speed, whether to send a status request or a range request). It
does no I/O; the caller sends the requests and commands the waypoint.

States and transitions (checked in this order on every step):

* ``await_status`` -- the start state: hold position and ask for a status
  report. A request is sent on the first step and again only once
  ``status_timeout_s`` has passed since the last request (no spamming).
* Any received report while in ``await_status``, ``follow`` or ``loiter``
  -> ``follow`` with a fresh :func:`~coopnav.planner.carrot.plan`
  (leaving ``loiter`` when comms return).
* In ``complete_track`` a report that answers the outstanding request (sent
  at or after it) is kept for when the track is done; an *unasked* report
  (none outstanding, or sent before the request: the LV changed waypoint)
  -> ``follow`` at once with the new plan.
* No report for ``status_timeout_s`` (since the last report, or since the
  first step) in any state but ``loiter`` -> ``loiter``: Appendix C's box
  around the FV's position at that moment, at ``LOITER_SPEED_MPS``, asking
  for a status every ``status_timeout_s``.
* ``follow``: steer for the carrot, re-planned every step. Within
  ``arrival_radius_m`` of it -> request a status (the thesis asks on
  waypoint arrival) and go to ``complete_track`` toward the LV's corrected
  current waypoint (the raster rule: finish the LV's track before turning).
  A report without a current waypoint has no track: -> ``await_status``.
* ``complete_track``: within ``arrival_radius_m`` of the LV's waypoint ->
  ``follow`` with the kept answer if one arrived, else ``await_status``.

The safety rule (:func:`~coopnav.planner.carrot.safe_waypoint`) is applied to
every commanded waypoint, loiter corners included, against the latest LV
estimate (frozen at its last value while loitering). With
``range_check_period_s > 0`` a range request is also raised on the first step
and every period after. Every status and range request is counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from coopnav import validate
from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, Point2, RelativeEstimate, StatusReport
from coopnav.planner.carrot import FtlCommand, FtlConfig, plan, safe_waypoint
from coopnav.planner.loiter import LOITER_SPEED_MPS, LoiterBox, loiter_box, next_loiter_point

FollowerState = Literal["await_status", "follow", "complete_track", "loiter"]

#: Default time without a status report after which comms count as lost (s).
DEFAULT_STATUS_TIMEOUT_S = 60.0
#: Default distance at which a waypoint counts as reached (m).
DEFAULT_ARRIVAL_RADIUS_M = 5.0


@dataclass(frozen=True, slots=True)
class FollowerConfig:
    """Settings of the FV's FTL behaviour.

    Attributes:
        ftl: The carrot planner's settings.
        status_timeout_s: No report for this long means comms are lost; also
            the least time between two status requests (s, > 0).
        arrival_radius_m: Distance at which a waypoint counts as reached (m, > 0).
        range_check_period_s: Period of the optional range check (s, >= 0;
            0 turns it off).
    """

    ftl: FtlConfig = field(default_factory=FtlConfig)
    status_timeout_s: float = DEFAULT_STATUS_TIMEOUT_S
    arrival_radius_m: float = DEFAULT_ARRIVAL_RADIUS_M
    range_check_period_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.ftl, FtlConfig):
            raise ConfigError(f"ftl={self.ftl!r} is not an FtlConfig; give FtlConfig(...)")
        validate.positive("status_timeout_s", self.status_timeout_s, "s")
        validate.positive("arrival_radius_m", self.arrival_radius_m, "m")
        validate.non_negative("range_check_period_s", self.range_check_period_s, "s")


@dataclass(frozen=True, slots=True)
class FollowerAction:
    """What the FV behaviour commands on one step.

    Attributes:
        waypoint: The commanded waypoint ``(north, east)`` (m), after the safety rule.
        speed: The commanded speed (m/s).
        request_status: Send a status request to the LV now.
        request_range: Send a range request (ping) to the LV now.
        state: The behaviour's state after this step.
        reason: A short note for logs on why this was commanded.
    """

    waypoint: Point2
    speed: float
    request_status: bool
    request_range: bool
    state: FollowerState
    reason: str


def _distance(a: Point2, b: Point2) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


class FtlFollower:
    """The FV's event-driven FTL state machine (see the module docstring).

    Attributes:
        name: The FV's vehicle name (``NavSample.vehicle``).
        leader: The LV's vehicle name (``StatusReport.vehicle``).
        config: The behaviour's settings.
        state: The current state.
        status_requests: Status requests raised so far.
        range_requests: Range requests raised so far.
    """

    def __init__(self, name: str, leader: str, config: FollowerConfig | None = None) -> None:
        """Start in ``await_status``.

        Args:
            name: The FV's vehicle name.
            leader: The LV's vehicle name.
            config: Settings; the defaults if ``None``.

        Raises:
            ConfigError: If a name is empty or both names are the same.
        """
        if not name or not leader:
            raise ConfigError(f"name={name!r}, leader={leader!r}: name both vehicles")
        if name == leader:
            raise ConfigError(f"name={name!r} equals leader; the FV cannot follow itself")
        self.name = name
        self.leader = leader
        self.config = FollowerConfig() if config is None else config
        self.state: FollowerState = "await_status"
        self.status_requests = 0
        self.range_requests = 0
        self._t: float | None = None
        self._last_heard = 0.0
        self._last_request: float | None = None
        self._outstanding: float | None = None
        self._last_range: float | None = None
        self._report: StatusReport | None = None
        self._pending: StatusReport | None = None
        self._lv_estimate: Point2 | None = None
        self._hold: Point2 = (0.0, 0.0)
        self._track_speed = 0.0
        self._box: LoiterBox | None = None
        self._box_index = 0

    def step(
        self,
        t: float,
        own: NavSample,
        report: StatusReport | None,
        correction: RelativeEstimate | None,
        distances_m: tuple[float, float] = (0.0, 0.0),
    ) -> FollowerAction:
        """Advance the state machine by one event or tick.

        Args:
            t: The step time (s, finite, not before the previous step).
            own: The FV's own navigation sample.
            report: A status report received since the last step, or ``None``.
            correction: The current relative-navigation correction, or ``None``.
            distances_m: ``(lv_m, fv_m)`` travelled since the last correction.

        Returns:
            The action for this step.

        Raises:
            MessageError: If ``t`` goes backwards, or a record names the wrong vehicle.
        """
        self._check_inputs(t, own, report)
        own_pos = (own.north, own.east)
        if self._t is None:  # first step: the timeout clock starts and the FV holds here
            self._last_heard = t
            self._hold = own_pos
        self._t = t
        reason = self._on_event(t, own_pos, report)
        waypoint, speed, ask, act_reason = self._act(t, own_pos, correction, distances_m)
        if self.state in ("await_status", "loiter") and (
            self._last_request is None or t - self._last_request >= self.config.status_timeout_s
        ):
            ask = True
        if ask:
            self.status_requests += 1
            self._last_request = t
            self._outstanding = t
        return FollowerAction(
            waypoint=waypoint,
            speed=speed,
            request_status=ask,
            request_range=self._range_due(t),
            state=self.state,
            reason=reason or act_reason,
        )

    def _check_inputs(self, t: float, own: NavSample, report: StatusReport | None) -> None:
        if not math.isfinite(t) or (self._t is not None and t < self._t):
            raise MessageError(f"step time t={t!r} is not finite or precedes the last step t={self._t!r}")
        if own.vehicle != self.name:
            raise MessageError(f"NavSample.vehicle={own.vehicle!r} is not this follower {self.name!r}")
        if report is not None and report.vehicle != self.leader:
            raise MessageError(f"StatusReport.vehicle={report.vehicle!r} is not the leader {self.leader!r}")

    def _on_event(self, t: float, own_pos: Point2, report: StatusReport | None) -> str:
        """Apply the report and timeout transitions; return the reason, or "" for none."""
        timeout = self.config.status_timeout_s
        if report is not None:
            self._last_heard = t
            answered = self._outstanding is not None and report.t_sent >= self._outstanding
            if answered:
                self._outstanding = None
            if self.state == "complete_track" and answered:
                self._pending = report
                return "answer kept until the LV's track is complete"
            self._report = report
            self.state = "follow"
            return "status report" if answered else "unasked report: new plan"
        if self.state != "loiter" and t - self._last_heard >= timeout:
            self.state = "loiter"
            self._box = loiter_box(own_pos)
            self._box_index = 0
            return f"no report for {timeout:g} s: comms lost"
        return ""

    def _act(
        self, t: float, own_pos: Point2, correction: RelativeEstimate | None, distances_m: tuple[float, float]
    ) -> tuple[Point2, float, bool, str]:
        """The current state's command: waypoint, speed, whether to ask for status, reason."""
        if self.state == "follow":
            cmd = self._plan(t, correction, own_pos, distances_m)
            if _distance(own_pos, cmd.waypoint) > self.config.arrival_radius_m:
                return cmd.waypoint, cmd.speed, False, "following the carrot"
            self._track_speed = cmd.speed
            if self._lv_wp(correction) is None:
                self._enter_await(own_pos)
                hold = self._safe(self._hold, own_pos)
                return hold, self.config.ftl.fv_min_speed_mps, True, "carrot reached, LV has no waypoint: asking"
            self.state = "complete_track"
            waypoint, speed, _ = self._complete_track(t, own_pos, correction, distances_m)
            return waypoint, speed, True, "carrot reached: asking for status, completing the LV's track"
        if self.state == "complete_track":
            waypoint, speed, reason = self._complete_track(t, own_pos, correction, distances_m)
            return waypoint, speed, False, reason
        if self.state == "await_status":
            return self._safe(self._hold, own_pos), self.config.ftl.fv_min_speed_mps, False, "awaiting status"
        waypoint, speed = self._loiter(own_pos)
        return waypoint, speed, False, "loitering until comms return"

    def _plan(
        self, t: float, correction: RelativeEstimate | None, own_pos: Point2, distances_m: tuple[float, float]
    ) -> FtlCommand:
        assert self._report is not None  # follow and complete_track are entered with a report
        cmd = plan(self.config.ftl, self._report, correction, own_pos, distances_m[0], distances_m[1], t)
        self._lv_estimate = cmd.lv_estimate
        return cmd

    def _lv_wp(self, correction: RelativeEstimate | None) -> Point2 | None:
        """The LV's current waypoint from the followed report, corrected (Eq. 24)."""
        assert self._report is not None
        wp = self._report.current_wp
        if wp is None:
            return None
        cn, ce = (0.0, 0.0) if correction is None else (correction.offset_north, correction.offset_east)
        return (wp[0] + cn, wp[1] + ce)

    def _complete_track(
        self, t: float, own_pos: Point2, correction: RelativeEstimate | None, distances_m: tuple[float, float]
    ) -> tuple[Point2, float, str]:
        self._plan(t, correction, own_pos, distances_m)  # refreshes the LV estimate
        target = self._lv_wp(correction)
        assert target is not None  # complete_track is entered only with an LV waypoint
        waypoint = self._safe(target, own_pos)
        if _distance(own_pos, waypoint) > self.config.arrival_radius_m:
            return waypoint, self._track_speed, "completing the LV's track"
        if self._pending is not None:
            self._report, self._pending = self._pending, None
            self.state = "follow"
            cmd = self._plan(t, correction, own_pos, distances_m)
            return cmd.waypoint, cmd.speed, "track complete: following the kept answer"
        self._enter_await(own_pos)
        return self._safe(self._hold, own_pos), self.config.ftl.fv_min_speed_mps, "track complete: awaiting status"

    def _enter_await(self, own_pos: Point2) -> None:
        self.state = "await_status"
        self._hold = own_pos

    def _loiter(self, own_pos: Point2) -> tuple[Point2, float]:
        assert self._box is not None
        self._box_index = next_loiter_point(self._box, own_pos, self.config.arrival_radius_m, self._box_index)
        return self._safe(self._box[self._box_index], own_pos), LOITER_SPEED_MPS

    def _safe(self, point: Point2, own_pos: Point2) -> Point2:
        if self._lv_estimate is None:
            return (float(point[0]), float(point[1]))
        course = None if self._report is None else self._report.course
        return safe_waypoint(self.config.ftl, point, own_pos, self._lv_estimate, lv_course=course)[0]

    def _range_due(self, t: float) -> bool:
        period = self.config.range_check_period_s
        if period <= 0.0 or (self._last_range is not None and t - self._last_range < period):
            return False
        self._last_range = t
        self.range_requests += 1
        return True

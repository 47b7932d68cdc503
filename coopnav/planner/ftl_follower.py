"""The follower's (FV's) follow-the-leader behaviour: thesis Fig. 59 as a state machine.

:class:`FtlFollower` is event driven and pure: each :meth:`FtlFollower.step`
takes the FV's navigation sample, any newly received LV status report, any
newly measured range and the current relative-navigation correction, and
returns a :class:`FollowerAction`. It does no I/O; the caller sends the
requests and commands the waypoint.

The FV works on one LV leg at a time: the LV waypoint it follows and the
course into it. Between reports it predicts the LV along the LV's reported
plan (:mod:`coopnav.planner.lv_belief`). Its states and their transitions are
:data:`~coopnav.planner.ftl_follower_config.FollowerState`'s docstring.

The safety rule (:func:`~coopnav.planner.carrot.safe_waypoint`) is applied to
every commanded waypoint against the latest LV estimate, and against every
other vehicle the FV hears of (:mod:`coopnav.planner.neighbours`). Every status
and range request is counted: bandwidth is the thesis's first objective.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from coopnav.errors import ConfigError, MessageError
from coopnav.frames import course_of
from coopnav.messages import NavSample, Point2, RelativeEstimate, StatusReport
from coopnav.planner.carrot import FtlCommand, plan
from coopnav.planner.correction_procedure import range_check_error, tp_position, tp_speed
from coopnav.planner.formation import formation_waypoint
from coopnav.planner.ftl_follower_config import FollowerAction, FollowerState, FtlFollowerConfig
from coopnav.planner.loiter import LOITER_SPEED_MPS, LoiterBox, loiter_box, next_loiter_point
from coopnav.planner.lv_belief import corrected_point, is_retask, predict_report
from coopnav.planner.neighbours import Heard, Neighbour, clear_of
from coopnav.planner.safety import gap_limited_speed, safe_waypoint, way_speed

__all__ = ["FtlFollower"]

Leg = tuple[Point2, float]


class FtlFollower:
    """The FV's event-driven FTL state machine (see the module docstring).

    Attributes:
        name: The FV's vehicle name (``NavSample.vehicle``).
        leader: The LV's vehicle name (``StatusReport.vehicle``).
        config: The behaviour's settings.
        state: The current state.
        status_requests: Status requests raised so far.
        range_requests: Range requests raised so far.
        procedures: Correction procedures (TP sequences) started.
    """

    def __init__(
        self, name: str, leader: str, config: FtlFollowerConfig | None = None, followers: tuple[str, ...] = ()
    ) -> None:
        """Start in ``await_status``.

        Args:
            name: The FV's vehicle name.
            leader: The LV's vehicle name.
            config: Settings; the defaults if ``None``.
            followers: Vehicles that follow this FV (a convoy): their reports are in its own
                DR frame (they tell it their plans in their leader's frame), every other
                vehicle's in the LV's.

        Raises:
            ConfigError: If a name is empty or both names are the same.
        """
        if not name or not leader:
            raise ConfigError(f"name={name!r}, leader={leader!r}: name both vehicles")
        if name == leader:
            raise ConfigError(f"name={name!r} equals leader; the FV cannot follow itself")
        self.name = name
        self.leader = leader
        self.config = FtlFollowerConfig() if config is None else config
        self.state: FollowerState = "await_status"
        self.status_requests = 0
        self.range_requests = 0
        self.procedures = 0
        self._t: float | None = None
        self._outstanding: float | None = None
        self._last_request: float | None = None
        self._last_range: float | None = None
        self._report: StatusReport | None = None
        self._belief: StatusReport | None = None
        self._leg: Leg | None = None
        self._done_wp: Point2 | None = None
        self._lv_estimate: Point2 | None = None
        self._correction: RelativeEstimate | None = None
        self._range_errors_m: tuple[float, ...] = ()
        self._hold: Point2 = (0.0, 0.0)
        self._track_speed = 0.0
        self._box: LoiterBox | None = None
        self._box_index = 0
        self._tp_index = 0
        self._tp_asked: float | None = None
        self._heard = Heard(name, leader, followers)
        self._neighbours: tuple[Neighbour, ...] = ()
        self._track: tuple[Point2, Point2 | None] | None = None

    @property
    def lv_estimate(self) -> Point2 | None:
        """Where the FV last estimated the LV to be (corrected and predicted), in its own DR frame."""
        return self._lv_estimate

    @property
    def neighbours(self) -> tuple[Neighbour, ...]:
        """The other vehicles heard of, as predicted at the last step (in the FV's DR frame)."""
        return self._neighbours

    @property
    def track(self) -> tuple[Point2, Point2 | None] | None:
        """The end of the LV's track the FV flies (and the LV's waypoint after it), in its own DR frame.

        ``None`` unless it follows or completes a track. It flies through that end whatever
        carrot it steers to on the way (the raster rule), so a follower of it that is told
        this end turns where it turns (:func:`~coopnav.planner.relay.followers_plan`).
        """
        return self._track

    @property
    def belief(self) -> StatusReport | None:
        """The LV's latest report as the FV predicts it now (in the LV's DR frame, uncorrected)."""
        return self._belief

    # --- the step -------------------------------------------------------------------------------
    def step(
        self,
        t: float,
        own: NavSample,
        report: StatusReport | None,
        correction: RelativeEstimate | None,
        distances_m: tuple[float, float] = (0.0, 0.0),
        range_m: float | None = None,
        heard: Sequence[StatusReport] = (),
    ) -> FollowerAction:
        """Advance the state machine by one event or tick.

        Args:
            t: The step time (s, finite, not before the previous step).
            own: The FV's own navigation sample.
            report: A status report received since the last step, or ``None``.
            correction: The current relative-navigation correction, or ``None``.
            distances_m: ``(lv_m, fv_m)`` travelled since the last correction (Eq. 27).
            range_m: A range to the LV measured since the last step (slant, m), or ``None``.
            heard: Reports of other vehicles received since the last step (in the LV's DR
                frame, or the FV's own for its followers: :mod:`coopnav.planner.neighbours`):
                the FV keeps clear of them too.

        Returns:
            The action for this step.

        Raises:
            MessageError: If ``t`` goes backwards, or a record names the wrong vehicle.
        """
        self._check_inputs(t, own, report, range_m)
        self._heard.keep(heard)
        own_pos = (own.north, own.east)
        if self._t is None:  # first step: the FV holds here
            self._hold = own_pos
        self._t, self._correction = t, correction
        reason = self._on_report(t, own_pos, report)
        if self._report is not None:
            self._belief = self._predict(self._report, t)
        reason = self._on_range(t, own, correction, range_m) or reason
        reason = self._on_silence(t, own_pos) or reason
        reason = self._on_tp_timeout(t) or reason
        if self._belief is not None:  # every state's safety rule works against the LV as predicted now
            self._lv_estimate = self._corrected(self._belief, correction)
        waypoint, speed, ask, act_reason = self._act(t, own_pos, correction, distances_m)
        following = self.state in ("follow", "complete_track") and self._leg is not None
        self._track = self._track_end(correction) if following else None
        speed = self._out_of_the_way(own_pos, waypoint, speed)
        self._neighbours = self._heard.now(t, correction)
        waypoint, speed, cleared = clear_of(self.config.ftl, waypoint, speed, own_pos, self._neighbours)
        if cleared:  # pushed clear of a neighbour: still never into the LV's clearance
            waypoint = self._safe(waypoint, own_pos)
        if (self.state in ("await_status", "loiter") or self._timed_out(t)) and self._may_ask(t):
            ask = True
        if ask:
            self.status_requests += 1
            self._last_request = t
            if self._outstanding is None:
                self._outstanding = t
        return FollowerAction(waypoint, speed, ask, self._range_due(t), self.state, reason or act_reason)

    def _check_inputs(self, t: float, own: NavSample, report: StatusReport | None, range_m: float | None) -> None:
        if not math.isfinite(t) or (self._t is not None and t < self._t):
            raise MessageError(f"step time t={t!r} is not finite or precedes the last step t={self._t!r}")
        if own.vehicle != self.name:
            raise MessageError(f"NavSample.vehicle={own.vehicle!r} is not this follower {self.name!r}")
        if report is not None and report.vehicle != self.leader:
            raise MessageError(f"StatusReport.vehicle={report.vehicle!r} is not the leader {self.leader!r}")
        if range_m is not None and not (math.isfinite(range_m) and range_m >= 0.0):
            raise MessageError(f"range_m={range_m!r} is not a finite non-negative range; drop it before the step")

    def _predict(self, report: StatusReport, t: float) -> StatusReport:
        """The LV as the FV believes it now; the thesis's FV (no prediction) knows only the current leg."""
        if self.config.max_prediction_s == 0.0:
            report = dataclasses.replace(report, next_wp=None)
        return predict_report(report, max(t, report.t_sent))

    def _timed_out(self, t: float) -> bool:
        """Whether the oldest unanswered request has waited ``status_timeout_s``: the status timeout."""
        return self._outstanding is not None and t - self._outstanding >= self.config.status_timeout_s

    def _may_ask(self, t: float) -> bool:
        # With nothing to follow the FV retries sooner: a lost request or answer would
        # otherwise leave it holding for a whole status timeout while the LV flies on.
        every = self.config.retry_s if self.state == "await_status" else self.config.status_timeout_s
        return self._last_request is None or t - self._last_request >= every

    # --- events ---------------------------------------------------------------------------------
    def _on_report(self, t: float, own_pos: Point2, report: StatusReport | None) -> str:
        if report is None:
            return ""
        self._outstanding = None
        known = self._report.plan if self._report is not None else ()
        if self._leg is not None:
            known = (self._leg[0], *known)
        self._report = report
        self._belief = self._predict(report, t)
        if self.state in ("await_status", "loiter"):
            was = self.state
            self._start_leg(self._belief)
            return "comms back: following" if was == "loiter" else "status report: following"
        if self.state in ("follow", "complete_track") and is_retask(report, known):
            self._start_leg(self._belief)
            return "LV changed its plan: following the new one"
        return ""

    def _on_range(self, t: float, own: NavSample, correction: RelativeEstimate | None, range_m: float | None) -> str:
        if range_m is None or self._belief is None:
            return ""
        if self.state == "test_points":
            if self._tp_asked is not None:
                return self._next_test_point("TP range taken")
            return ""
        cfg = self.config
        off_m = range_check_error(own, self._corrected(self._belief, correction), self._belief.depth, range_m)
        # Two ranges in a row this far off say the estimate is wrong by at least the lesser,
        # whatever its covariance says; one alone may be a spurious range.
        self._range_errors_m = (*self._range_errors_m[-1:], abs(off_m))
        if not cfg.test_points or self.state not in ("follow", "complete_track"):
            return ""
        if abs(off_m) <= cfg.range_check_threshold_m:
            return ""
        self.state, self._tp_index, self._tp_asked = "test_points", 0, None
        self.procedures += 1
        return f"range check off by {off_m:+.1f} m: correction procedure"

    def _on_tp_timeout(self, t: float) -> str:
        tp_asked = self._tp_asked
        if self.state != "test_points" or tp_asked is None or t - tp_asked < self.config.test_point_timeout_s:
            return ""
        return self._next_test_point("no range at the TP")

    def _on_silence(self, t: float, own_pos: Point2) -> str:
        cfg = self.config
        if self.state == "loiter" or self._outstanding is None or t - self._outstanding < cfg.status_timeout_s:
            return ""
        waited = t - self._outstanding
        used_up = self._belief is None or self._belief.current_wp is None
        if cfg.max_prediction_s > 0.0 and not used_up and waited < cfg.max_prediction_s:
            return ""
        self.state = "loiter"
        self._box, self._box_index = loiter_box(own_pos), 0
        why = "no LV plan left to follow" if used_up or cfg.max_prediction_s == 0.0 else "prediction too old"
        return f"request unanswered for {waited:g} s and {why}: loitering"

    # --- the states' commands -------------------------------------------------------------------
    def _act(
        self, t: float, own_pos: Point2, correction: RelativeEstimate | None, distances_m: tuple[float, float]
    ) -> tuple[Point2, float, bool, str]:
        """The current state's command: waypoint, speed, whether to ask for status, reason."""
        belief = self._belief
        if self.state == "await_status" and belief is not None and belief.current_wp not in (None, self._done_wp):
            self._start_leg(belief)
        if self.state == "follow":
            cmd = self._plan(t, correction, own_pos, distances_m)
            if self._leg is None or math.dist(own_pos, cmd.waypoint) > self.config.arrival_radius_m:
                return cmd.waypoint, cmd.speed, False, "following the carrot"
            self.state, self._track_speed = "complete_track", cmd.speed
            # Ask only if no report has yet said where the LV goes after this waypoint.
            ask = self._report is not None and self._report.current_wp == self._leg[0] and self._may_ask(t)
            return (*self._complete_track(t, own_pos, correction, distances_m)[:2], ask,
                    "carrot reached: completing the LV's track")  # fmt: skip
        if self.state == "complete_track":
            waypoint, speed, reason = self._complete_track(t, own_pos, correction, distances_m)
            return waypoint, speed, False, reason
        if self.state == "test_points":
            return self._test_point(t, own_pos, correction)
        if self.state == "await_status":
            return self._safe(self._hold, own_pos), self.config.ftl.fv_min_speed_mps, False, "awaiting status"
        assert self._box is not None
        self._box_index = next_loiter_point(self._box, own_pos, self.config.arrival_radius_m, self._box_index)
        return self._safe(self._box[self._box_index], own_pos), LOITER_SPEED_MPS, False, "loitering"

    def _start_leg(self, belief: StatusReport) -> None:
        self.state = "follow"
        self._leg = None if belief.current_wp is None else (belief.current_wp, belief.course)

    def _plan(
        self, t: float, correction: RelativeEstimate | None, own_pos: Point2, distances_m: tuple[float, float]
    ) -> FtlCommand:
        observed = min(self._range_errors_m) if len(self._range_errors_m) == 2 else 0.0
        cmd = plan(self.config.ftl, self._leg_report(), correction, own_pos, distances_m[0], distances_m[1], t,
                   observed_error_m=observed)  # fmt: skip
        self._lv_estimate = cmd.lv_estimate
        return cmd

    def _leg_report(self) -> StatusReport:
        """The LV's belief on the leg followed: its waypoint and course, and the waypoint after it."""
        belief = self._belief
        assert belief is not None  # follow and complete_track are entered with a report
        if self._leg is None:
            return belief
        # If the prediction has moved on past the leg's waypoint, its current one comes next.
        after = belief.next_wp if belief.current_wp == self._leg[0] else belief.current_wp
        return dataclasses.replace(belief, current_wp=self._leg[0], course=self._leg[1], next_wp=after)

    def _complete_track(
        self, t: float, own_pos: Point2, correction: RelativeEstimate | None, distances_m: tuple[float, float]
    ) -> tuple[Point2, float, str]:
        cmd = self._plan(t, correction, own_pos, distances_m)  # refreshes the LV estimate
        assert self._leg is not None
        assert self._belief is not None
        waypoint = self._safe(self._track_end(correction)[0], own_pos)
        if math.dist(own_pos, waypoint) > self.config.arrival_radius_m:
            # The arrival speed, still never closing on the LV inside the carrot's offset.
            speed = gap_limited_speed(self.config.ftl, self._track_speed, own_pos, cmd.lv_estimate,
                                      self._belief.speed, self.config.ftl.slot_distance(cmd.d_offset_m))  # fmt: skip
            return waypoint, speed, "completing the LV's track"
        self._done_wp = self._leg[0]
        if self._belief.current_wp not in (None, self._done_wp):
            self._start_leg(self._belief)
            cmd = self._plan(t, correction, own_pos, distances_m)
            return cmd.waypoint, cmd.speed, "track complete: next LV leg"
        self.state, self._hold = "await_status", own_pos
        return self._safe(own_pos, own_pos), self.config.ftl.fv_min_speed_mps, "track complete: awaiting status"

    def _test_point(
        self, t: float, own_pos: Point2, correction: RelativeEstimate | None
    ) -> tuple[Point2, float, bool, str]:
        cfg = self.config
        assert self._belief is not None
        lv = self._corrected(self._belief, correction)
        self._lv_estimate = lv
        tp = tp_position(cfg.test_points[self._tp_index], lv, self._belief.course)
        if self._tp_asked is None and math.dist(own_pos, tp) <= cfg.arrival_radius_m:
            self._tp_asked = t
            self._last_range = None  # range now: the TP is where the range must be taken
        speed = tp_speed(cfg.ftl, self._tp_asked is not None, self._belief.speed)
        return self._safe(tp, own_pos), speed, False, f"correction procedure: TP{self._tp_index + 1}"

    def _next_test_point(self, why: str) -> str:
        self._tp_index, self._tp_asked = self._tp_index + 1, None
        if self._tp_index < len(self.config.test_points):
            return f"{why}: on to TP{self._tp_index + 1}"
        assert self._belief is not None
        self._start_leg(self._belief)
        return f"{why}: procedure done, following"

    # --- helpers --------------------------------------------------------------------------------
    def _track_end(self, correction: RelativeEstimate | None) -> tuple[Point2, Point2 | None]:
        """The end of the LV's track on the leg followed (in a formation, of its track moved abeam), and the next.

        The next is the LV's waypoint after the leg's, moved abeam of the leg into it (no turn after it is known).
        """
        leg = self._leg_report()
        assert leg.current_wp is not None
        starboard = self.config.ftl.starboard_m
        end = corrected_point(leg.current_wp, correction)
        nxt = None if leg.next_wp is None else corrected_point(leg.next_wp, correction)
        track_end = formation_waypoint(end, leg.course, nxt, starboard)
        if nxt is None or math.dist(nxt, end) == 0.0:
            return track_end, None
        return track_end, formation_waypoint(nxt, float(course_of((nxt[0] - end[0], nxt[1] - end[1]))), None, starboard)

    def _corrected(self, belief: StatusReport, correction: RelativeEstimate | None) -> Point2:
        return corrected_point((belief.north, belief.east), correction)

    def _lv_wp(self) -> Point2 | None:
        """The LV's waypoint as predicted now, corrected (``None``: none known), for the safety rule's way test."""
        belief = self._belief
        if belief is None or belief.current_wp is None:
            return None
        return corrected_point(belief.current_wp, self._correction)

    def _safe(self, point: Point2, own_pos: Point2) -> Point2:
        if self._lv_estimate is None:
            return (float(point[0]), float(point[1]))
        course = None if self._belief is None else self._belief.course
        return safe_waypoint(self.config.ftl, point, own_pos, self._lv_estimate, lv_course=course,
                             lv_wp=self._lv_wp())[0]  # fmt: skip

    def _out_of_the_way(self, own_pos: Point2, waypoint: Point2, speed: float) -> float:
        """The speed of an FV in the LV's way, whatever the state commands (a hold, a loiter): :func:`way_speed`."""
        lv_wp = self._lv_wp()
        if self._lv_estimate is None or self._belief is None or lv_wp is None:
            return speed
        return way_speed(self.config.ftl, speed, own_pos, waypoint, self._lv_estimate, self._belief.course, lv_wp)

    def _range_due(self, t: float) -> bool:
        period = self.config.range_check_period_s
        due = self.state == "test_points" and self._tp_asked is not None and self._last_range is None
        if not due and (period <= 0.0 or (self._last_range is not None and t - self._last_range < period)):
            return False
        self._last_range = t
        self.range_requests += 1
        return True

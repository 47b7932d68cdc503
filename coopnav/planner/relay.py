"""A follower as the leader of its own followers: it reports what it really commands.

In a convoy the follower ``fv1`` is the leader of ``fv2``, which predicts fv1
between reports along the plan fv1 reported
(:func:`~coopnav.planner.lv_belief.predict_report`), as it would a leader. So fv1
reports what it really does: its DR position, the waypoint it is steering to
(``current_wp``) at the speed it commands, and after that the point of its slotted
plan it goes on to (``next_wp``, :func:`followers_plan`). A report of the slotted
plan alone puts fv1 where it would be with no drift and no delay, which is not
where it flies.

A follower re-plans every tick, so it cannot tell of every change. It tells its
followers (unasked) when their prediction of it, flown from its last report, has
drifted more than a tolerance from where it is, or a waypoint of its plan has
moved more than that: the dead-reckoning rule of distributed simulations. Their
prediction of it is then good to the tolerance, but for lost packets: nothing
acknowledges a report, so it tells them again after a while without telling them,
which bounds how long a lost report leaves them predicting an old plan. That while
is long (a range check period) against a change of speed (a follower slowing from
its top speed to its least is a metre a second off), so until it has passed it also
judges their prediction by the report before the last, which a follower that lost
the last one still predicts from: a lost report is made good at the next chance,
not at the refresh. The channel
is shared and slow (a report holds it for seconds), so it tells them no more often
than a least interval (:class:`RelayConfig`).

Pure but for the last report sent; no I/O. Points are ``(north, east)`` metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.messages import NavSample, Point2, StatusReport, StatusRequest
from coopnav.planner.ftl_follower_config import DEFAULT_ARRIVAL_RADIUS_M
from coopnav.planner.ftl_leader import FtlLeader, LeaderAction, LeaderPlan
from coopnav.planner.lv_belief import predict_report

__all__ = ["FollowerRelay", "RelayConfig", "followers_plan"]

#: Air time of one status report at the channel's default rate (s; ``sim.modem``'s default packet).
_PACKET_S = 2.0


def followers_plan(
    here: Point2, waypoint: Point2, speed: float, slotted: LeaderPlan, tolerance_m: float,
    track: tuple[Point2, Point2 | None] | None = None,
) -> LeaderPlan:  # fmt: skip
    """The plan a follower reports: from where it is, to the waypoint it steers to, then on along its slot.

    A follower on its way to the end of the track it flies (its carrot, or the end itself,
    within ``tolerance_m`` of the line from it to that end) reports that end and the
    waypoint after it: it turns there (the raster rule), and a follower of it told only of
    its carrot would turn toward the next carrot early and cut the corner, gaining on it by
    as much as the leg between two turns. Otherwise (a waypoint the safety rules moved off
    its way) the point after the commanded waypoint is the slotted plan's current waypoint,
    or its next one if the follower is already steering within ``tolerance_m`` of it.

    Args:
        here: The follower's DR position (m).
        waypoint: The waypoint it is commanded (after the safety rules, m).
        speed: The speed it is commanded (m/s).
        slotted: Its slotted plan (:func:`~coopnav.planner.convoy.slotted_plan`).
        tolerance_m: How near two points count as one (m).
        track: The end of the track it flies and the waypoint after it
            (:attr:`~coopnav.planner.ftl_follower.FtlFollower.track`), if it follows one.

    Returns:
        The plan to report.
    """
    if track is not None and _off_line(waypoint, here, track[0]) <= tolerance_m:
        return LeaderPlan(here, track[0], track[1], speed)
    after = slotted.current_wp
    if after is not None and math.dist(after, waypoint) <= tolerance_m:
        after = slotted.next_wp
    return LeaderPlan(here, waypoint, after, speed)


def _off_line(point: Point2, start: Point2, end: Point2) -> float:
    """The distance from a point to the segment from ``start`` to ``end`` (m)."""
    leg = (end[0] - start[0], end[1] - start[1])
    length2 = leg[0] * leg[0] + leg[1] * leg[1]
    along = 0.0
    if length2 > 0.0:
        along = min(1.0, max(0.0, ((point[0] - start[0]) * leg[0] + (point[1] - start[1]) * leg[1]) / length2))
    return math.dist(point, (start[0] + along * leg[0], start[1] + along * leg[1]))


def _moved(a: Point2 | None, b: Point2 | None, tolerance_m: float) -> bool:
    """Whether an optional point differs from another by more than the tolerance (or only one is given)."""
    if a is None or b is None:
        return (a is None) != (b is None)
    return math.dist(a, b) > tolerance_m


@dataclass(frozen=True, slots=True)
class RelayConfig:
    """When a follower tells its followers (and neighbours) of its plan unasked.

    Attributes:
        tolerance_m: Tell them when their prediction of it, or a waypoint of its plan, is
            off by more than this (m, > 0). Default: the arrival radius, within which a
            waypoint counts as reached, so a prediction that good is as good as the guidance.
        min_interval_s: Never sooner than this after the last unasked report (s, >= 0, at
            most ``refresh_s``). Default: five 2 s packets, so one link holds at most a fifth
            of the shared channel.
        refresh_s: Tell them again after this long without an unasked report, as a lost
            one is never acknowledged (s, > 0). Default: the FV's range check period in the
            drift scenarios, so a lost report is found out no later than a range would.
    """

    tolerance_m: float = DEFAULT_ARRIVAL_RADIUS_M
    min_interval_s: float = 5.0 * _PACKET_S
    refresh_s: float = 30.0

    def __post_init__(self) -> None:
        validate.positive("tolerance_m", self.tolerance_m, "m", limits.DISTANCE_M)
        validate.positive("refresh_s", self.refresh_s, "s", limits.DURATION_S)
        validate.non_negative("min_interval_s", self.min_interval_s, "s")
        if self.min_interval_s > self.refresh_s:
            raise ConfigError(
                f"min_interval_s={self.min_interval_s!r} s exceeds refresh_s={self.refresh_s!r} s; "
                "refresh at most as often as the interval allows"
            )


class FollowerRelay:
    """A follower's reports to its own followers (see the module docstring).

    Attributes:
        logic: The leader's logic that answers requests and sends the unasked reports
            (its ``answered`` and ``unasked`` counters).
        config: When it tells them.
    """

    def __init__(self, name: str, followers: Sequence[str], config: RelayConfig | None = None) -> None:
        """Create the relay.

        Args:
            name: The follower's name (the reports' vehicle).
            followers: The vehicles it reports to.
            config: When it tells them; the defaults if ``None``.

        Raises:
            ConfigError: If a name is bad (as :class:`FtlLeader`).
        """
        self.logic = FtlLeader(name, followers)
        self.config = RelayConfig() if config is None else config
        self._told: StatusReport | None = None
        self._before: StatusReport | None = None

    def step(self, t: float, nav: NavSample, plan: LeaderPlan, requests: Sequence[StatusRequest]) -> LeaderAction:
        """Answer the requests, and tell every follower of the plan if their prediction of it is off.

        Args:
            t: Time (s).
            nav: The follower's DR sample (in the frame its reports are in).
            plan: What it commands now (:func:`followers_plan`, same frame).
            requests: Status requests delivered since the last step.

        Returns:
            The reports to send.
        """
        plan = self._steady(plan)
        changed = self._off(t, nav, plan)
        action = self.logic.serve(t, nav, plan, requests, changed=changed)
        if changed:
            self._before, self._told = self._told, self.logic.report(t, nav, plan)
        return action

    def _steady(self, plan: LeaderPlan) -> LeaderPlan:
        """The plan with each waypoint within the tolerance of one told kept as told.

        A follower's correction of its leader's frame moves every waypoint a little at each
        range; told as moved, each would be a new plan to its followers
        (:func:`~coopnav.planner.lv_belief.is_retask`), who would drop the track they complete.
        """
        told = self._told
        if told is None:
            return plan
        known = [p for p in (told.current_wp, told.next_wp) if p is not None]

        def kept(p: Point2 | None) -> Point2 | None:
            near = None if p is None else next((k for k in known if math.dist(k, p) <= self.config.tolerance_m), None)
            return p if near is None else near

        return LeaderPlan(plan.previous_wp, kept(plan.current_wp), kept(plan.next_wp), plan.speed)

    def _off(self, t: float, nav: NavSample, plan: LeaderPlan) -> bool:
        told, cfg = self._told, self.config
        if told is None or t - told.t_sent >= cfg.refresh_s:
            return True
        if t - told.t_sent < cfg.min_interval_s:
            return False
        tol = cfg.tolerance_m
        before = self._before
        # The report before the last counts until a refresh would have made good its loss.
        held = (told,) if before is None or t - before.t_sent >= cfg.refresh_s else (told, before)
        drifted = any(self._drifted(r, t, nav) for r in held)
        # Against the plan as told, not as predicted: a waypoint the prediction has passed is no change.
        return drifted or _moved(told.current_wp, plan.current_wp, tol) or _moved(told.next_wp, plan.next_wp, tol)

    def _drifted(self, told: StatusReport, t: float, nav: NavSample) -> bool:
        """Whether a follower predicting the follower from ``told`` puts it more than the tolerance off."""
        predicted = predict_report(told, max(t, told.t_sent))
        return math.hypot(predicted.north - nav.north, predicted.east - nav.east) > self.config.tolerance_m

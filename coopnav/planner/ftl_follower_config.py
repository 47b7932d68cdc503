"""Settings and per-step output of the FV's follow-the-leader behaviour."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.messages import Point2
from coopnav.planner.ftl_config import FtlConfig

FollowerState = Literal["await_status", "follow", "complete_track", "test_points", "loiter"]
"""The FV's states (:class:`~coopnav.planner.ftl_follower.FtlFollower`) and what moves it between them:

* ``await_status`` (start): hold position, ask for a report (again every
  ``retry_s``). A report, or a prediction that reaches a new LV
  waypoint, -> ``follow``.
* ``follow``: steer for the carrot astern of the leg's waypoint at the
  speed of Eqs. 31-32, re-planned every step. Reaching it -> ``complete_track``
  to the LV's waypoint (the raster rule), asking for a report unless the LV
  has already said it turned (its unasked report on a waypoint change).
* ``complete_track``: on reaching the LV's waypoint, the next leg is the
  LV's current waypoint as now known or predicted -> ``follow``; with none
  (the plan is used up) -> ``await_status``.
* A report in ``follow`` or ``complete_track`` that names a waypoint outside
  the plan being followed is a retasking: -> ``follow`` on the new plan at
  once. A report that only advances along the known plan updates the
  prediction and leaves the leg alone, so the FV finishes the LV's track.
* ``test_points``: a range check whose range disagrees with the corrected LV
  position by more than ``range_check_threshold_m`` flies the correction
  procedure (:mod:`coopnav.planner.correction_procedure`): each TP (LV frame,
  moving with the predicted LV) in turn, a range at each; then -> ``follow``.
* Status timeout (a request unanswered for ``status_timeout_s``; silence without
  an outstanding request is normal in event-driven comms): ask again; -> ``loiter``
  (Appendix C's box where the FV is) once the prediction has passed the last
  LV waypoint known, or the request has waited ``max_prediction_s``. A report
  -> ``follow``.
"""

#: Default time without a status report after which comms count as lost (s).
DEFAULT_STATUS_TIMEOUT_S = 60.0
#: Default distance at which a waypoint counts as reached (m).
DEFAULT_ARRIVAL_RADIUS_M = 5.0
#: Default longest drop-out ridden through on the LV's known plan (s): three status timeouts.
DEFAULT_MAX_PREDICTION_S = 3.0 * DEFAULT_STATUS_TIMEOUT_S
#: Default retry of an unanswered request while the FV has nothing to follow (s): about three
#: round trips of a request and its answer (two 2 s packets, the LV's 1 s control tick, travel).
DEFAULT_RETRY_S = 15.0
#: Default range-check threshold (m): ten one-metre range sigmas, far outside range noise.
DEFAULT_RANGE_CHECK_THRESHOLD_M = 10.0


@dataclass(frozen=True, slots=True)
class FtlFollowerConfig:
    """Settings of the FV's FTL behaviour.

    Attributes:
        ftl: The carrot planner's settings.
        status_timeout_s: No report for this long is the "status timeout"
            event: ask again; also the least time between two requests (s, > 0).
        max_prediction_s: After a status timeout the FV keeps following its
            prediction of the LV along the LV's reported waypoints for up to this
            long since the last report, then loiters; it loiters earlier if the
            prediction passes the last waypoint it knows. 0 is the thesis's
            behaviour: no prediction past the LV's current waypoint, and loiter
            at the status timeout (s, >= 0).
        arrival_radius_m: Distance at which a waypoint counts as reached (m, > 0).
        range_check_period_s: Period of the range check (s, >= 0; 0 turns it off).
        range_check_threshold_m: A range check whose horizontal range differs
            from the one predicted from the corrected LV position by more than
            this says a new correction is needed (m, > 0).
        test_points: The correction procedure's TPs in the LV frame
            (ahead, starboard) in metres, flown when a range check says a new
            correction is needed (empty: the estimator corrects from the checks
            alone and no procedure is flown).
        test_point_timeout_s: Give up waiting for a TP's range after this long (s, > 0).
        retry_s: While awaiting status (nothing to follow), ask again this often
            (s, > 0, at most ``status_timeout_s``).
    """

    ftl: FtlConfig = field(default_factory=FtlConfig)
    status_timeout_s: float = DEFAULT_STATUS_TIMEOUT_S
    max_prediction_s: float = DEFAULT_MAX_PREDICTION_S
    arrival_radius_m: float = DEFAULT_ARRIVAL_RADIUS_M
    range_check_period_s: float = 0.0
    range_check_threshold_m: float = DEFAULT_RANGE_CHECK_THRESHOLD_M
    test_points: tuple[Point2, ...] = ()
    test_point_timeout_s: float = DEFAULT_STATUS_TIMEOUT_S
    retry_s: float = DEFAULT_RETRY_S

    def __post_init__(self) -> None:
        if not isinstance(self.ftl, FtlConfig):
            raise ConfigError(f"ftl={self.ftl!r} is not an FtlConfig; give FtlConfig(...)")
        validate.positive("status_timeout_s", self.status_timeout_s, "s")
        validate.non_negative("max_prediction_s", self.max_prediction_s, "s")
        validate.positive("arrival_radius_m", self.arrival_radius_m, "m")
        validate.non_negative("range_check_period_s", self.range_check_period_s, "s")
        validate.positive("range_check_threshold_m", self.range_check_threshold_m, "m")
        validate.positive("test_point_timeout_s", self.test_point_timeout_s, "s")
        validate.positive("retry_s", self.retry_s, "s")
        if self.retry_s > self.status_timeout_s:
            raise ConfigError(
                f"retry_s={self.retry_s!r} s exceeds status_timeout_s={self.status_timeout_s!r} s; "
                "retry at most as rarely as the timeout"
            )
        for i, tp in enumerate(self.test_points):
            if len(tp) != 2 or not all(math.isfinite(c) for c in tp):
                raise ConfigError(f"test_points[{i}]={tp!r} is not a finite (ahead, starboard) pair in metres")
        if len(self.test_points) == 1:
            raise ConfigError("test_points has one point; a correction needs at least two (or none)")
        if self.test_points and self.range_check_period_s == 0.0:
            raise ConfigError("test_points are flown when a range check fails: set range_check_period_s > 0")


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

"""The thesis's scripted test-point follower (Ch. IV.F.3, Figs. 43-44).

The FV asks the LV for a status report, places the preprogrammed TPs by the
LV's reported course and position (Eqs. 12-13, extrapolated with the reported
speed to the present), flies to each TP, matches the LV's course and speed
there, asks for a fresh report, and ranges. It stores its DR position relative
to the LV's (Eq. 14) at the range's time with the range, and after the last TP
solves for the correction with :mod:`coopnav.correction` (two-point or
multi-point) and logs it. It then holds station on TP1 with the correction
applied until the next procedure is due.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

from coopnav import limits, validate
from coopnav.correction import (
    Correction,
    TestPointLayout,
    multi_point_correction,
    place_test_points,
    two_point_correction,
)
from coopnav.errors import CoopnavError
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import unit_vector
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.models.motion import dead_reckon
from sim.acoustics import Delivery
from sim.behaviours import Command, Modem, Point

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class TestPointConfig:
    """Settings of the scripted test-point follower.

    Attributes:
        leader: The LV's name.
        points: TPs in the LV frame ``(north, east)`` (Fig. 46 layout by default).
        max_speed_mps: Transit speed to a TP.
        tp_radius_m: Distance from a TP at which station-keeping starts.
        settle_s: Time spent matching the LV's course and speed before ranging.
        status_timeout_s: Give up waiting for a report or a range after this long.
        repeat_period_s: Start a new procedure this long after the last one ended
            (0: only once).
        station_gain: Speed correction per metre of along-track station error (1/s).
        range_sigma_m: Range sigma given to the correction's covariance.
        start_after_s: Hold station on TP1 (uncorrected) until this time, then
            start the first procedure (the thesis's "DR time before correction").
        refresh_s: While holding station, ask for a fresh report this often.
        range_period_s: Also range to the LV this often, whatever the procedure
            is doing (0: only at the TPs); a range every modem cycle feeds the
            EKF and the factor graph.
    """

    __test__ = False

    leader: str = "lv"
    points: tuple[tuple[float, float], ...] = ((-200.0, 100.0), (-200.0, -100.0))
    max_speed_mps: float = 2.0
    tp_radius_m: float = 10.0
    settle_s: float = 20.0
    status_timeout_s: float = 30.0
    repeat_period_s: float = 0.0
    station_gain: float = 0.05
    range_sigma_m: float = 1.0
    start_after_s: float = 0.0
    refresh_s: float = 60.0
    range_period_s: float = 0.0

    def __post_init__(self) -> None:
        TestPointLayout.from_pairs(self.points)  # validates the TPs
        validate.positive("max_speed_mps", self.max_speed_mps, "m/s")
        validate.positive("tp_radius_m", self.tp_radius_m, "m", limits.DISTANCE_M)
        validate.non_negative("settle_s", self.settle_s, "s")
        validate.positive("status_timeout_s", self.status_timeout_s, "s")
        validate.non_negative("repeat_period_s", self.repeat_period_s, "s")
        validate.non_negative("station_gain", self.station_gain, "1/s")
        validate.positive("range_sigma_m", self.range_sigma_m, "m")
        validate.non_negative("start_after_s", self.start_after_s, "s")
        validate.positive("refresh_s", self.refresh_s, "s")
        validate.non_negative("range_period_s", self.range_period_s, "s")


class TestPointFollower:
    """State machine: ``request`` -> ``transit`` -> ``settle`` -> ``ranging`` per TP, then ``station``."""

    __test__ = False

    def __init__(self, name: str, config: TestPointConfig, depth_m: float) -> None:
        """Create the behaviour.

        Args:
            name: The FV's name.
            config: Its settings.
            depth_m: The FV's own depth (for the depth difference to the LV).
        """
        self.name = name
        self.config = config
        self.depth_m = depth_m
        self.layout = TestPointLayout.from_pairs(config.points)
        self.state = "request"
        self.outputs: list[Message] = []
        self.corrections: list[Correction] = []
        self.correction: Point = (0.0, 0.0)
        self._report: StatusReport | None = None
        self._tp = 0
        self._since = 0.0
        self._asked = -math.inf
        self._samples: list[tuple[Point, float, float]] = []
        # The FV's own DR, to look up its position at a range's time (the same track the estimators keep).
        self._dr = DrTrack(name)
        self._done_at = -math.inf
        self.failed_solves = 0
        self._last_periodic = -math.inf

    # --- what the FV believes about the LV -------------------------------------------------
    def lv_predicted(self, t: float) -> Point | None:
        """The LV's position now, from its last report dead-reckoned forward."""
        r = self._report
        if r is None:
            return None
        return dead_reckon(r.north, r.east, r.course, r.speed, t - r.t_sent)

    def tp_position(self, k: int, t: float) -> Point:
        """Where TP ``k`` is now, by the last report (Eqs. 12-13)."""
        lv = self.lv_predicted(t)
        assert self._report is not None
        assert lv is not None
        placed = place_test_points(self.layout.horizontal[k : k + 1], lv, self._report.course)
        return (float(placed[0, 0]), float(placed[0, 1]))

    # --- the loop ----------------------------------------------------------------------------
    def update(self, t: float, nav: NavSample, inbox: Sequence[Delivery], modem: Modem) -> Command:
        """One control tick.

        Args:
            t: Time (s).
            nav: The FV's DR sample.
            inbox: Delivered messages.
            modem: The FV's modem.

        Returns:
            The command.
        """
        cfg = self.config
        self._receive(t, nav, inbox)
        if cfg.range_period_s > 0.0 and t - self._last_periodic >= cfg.range_period_s:
            modem.request_range(cfg.leader)
            self._last_periodic = t
        here = (nav.north, nav.east)
        if self.state in ("request", "station"):
            self._between_procedures(t, modem)
        if self.state == "transit":
            target = self.tp_position(self._tp, t)
            if math.dist(here, target) <= cfg.tp_radius_m:
                self.state, self._since = "settle", t
                modem.request_status(cfg.leader)
            return Command(target, cfg.max_speed_mps)
        if self.state == "settle" and t - self._since >= cfg.settle_s:
            modem.request_range(cfg.leader)
            self.state, self._since = "ranging", t
        if self.state == "ranging" and t - self._since > cfg.status_timeout_s:
            modem.request_range(cfg.leader)  # the range was lost: try again
            self._since = t
        if self.state in ("settle", "ranging"):
            return self._station(self._tp, t, here)
        if self._report is None:
            return Command(here, 0.0)
        return self._station(0, t, here)

    def _receive(self, t: float, nav: NavSample, inbox: Sequence[Delivery]) -> None:
        self._dr.add(DrPose(t, nav.north, nav.east, nav.heading, nav.speed, nav.depth))
        for msg in inbox:
            if isinstance(msg, StatusReport) and msg.vehicle == self.config.leader:
                self._report = msg
            elif (
                isinstance(msg, RangeMeasurement) and msg.src == self.name and self.state == "ranging"
                and msg.t >= self._since
            ):  # fmt: skip
                self._record(msg)  # the first range taken while on station at this TP

    def _between_procedures(self, t: float, modem: Modem) -> None:
        """Keep the LV's report fresh, and start a procedure when one is due."""
        cfg = self.config
        fresh = self._report is not None and t - self._report.t_received < cfg.refresh_s
        if not fresh and t - self._asked > cfg.status_timeout_s:
            modem.request_status(cfg.leader)
            self._asked = t
        if self._report is not None and self._due(t):
            self.state, self._tp, self._samples = "transit", 0, []

    def _due(self, t: float) -> bool:
        """Whether a procedure should start now."""
        if t < self.config.start_after_s:
            return False
        if not self.corrections and self.failed_solves == 0:
            return True
        return self.config.repeat_period_s > 0.0 and t - self._done_at >= self.config.repeat_period_s

    def _station(self, k: int, t: float, here: Point) -> Command:
        """Match the LV's course and speed at TP ``k`` (a carrot ahead along the LV's course)."""
        assert self._report is not None
        offset = self.correction if self.state == "station" else (0.0, 0.0)
        tp = self.tp_position(k, t)
        tp = (tp[0] + offset[0], tp[1] + offset[1])
        along = unit_vector(self._report.course)
        lag = float((tp[0] - here[0]) * along[0] + (tp[1] - here[1]) * along[1])
        speed = min(self.config.max_speed_mps, max(0.0, self._report.speed + self.config.station_gain * lag))
        carrot_m = max(20.0, 2.0 * self.config.tp_radius_m)
        carrot = (tp[0] + carrot_m * float(along[0]), tp[1] + carrot_m * float(along[1]))
        return Command(carrot, speed, tp)

    def _record(self, rng: RangeMeasurement) -> None:
        lv = self.lv_predicted(rng.t)
        assert lv is not None
        assert self._report is not None
        at = self._dr.at(rng.t)
        fv = (at.north, at.east)
        d = (fv[0] - lv[0], fv[1] - lv[1])  # Eq. 14
        self._samples.append((d, rng.range_m, self.depth_m - self._report.depth))
        self._tp += 1
        if self._tp < len(self.layout.points):
            self.state = "transit"
            return
        self._solve(rng.t)

    def _solve(self, t: float) -> None:
        pts = [s[0] for s in self._samples]
        ranges = [s[1] for s in self._samples]
        dz = [s[2] for s in self._samples]
        sigma = self.config.range_sigma_m
        try:
            if len(pts) == 2:
                c = two_point_correction(pts[0], pts[1], ranges[0], ranges[1], depth1_m=dz[0], depth2_m=dz[1],
                                         prior=self.correction, range_sigma_m=sigma)  # fmt: skip
            else:
                c = multi_point_correction(pts, ranges, depths_m=dz, range_sigma_m=sigma)
            self.corrections.append(c)
            self.correction = (c.north, c.east)
            self.outputs.append(c.as_estimate(t))
        except CoopnavError as exc:
            self.failed_solves += 1
            _LOG.warning("%s: correction at t=%.1f s failed (%s); keeping the previous one", self.name, t, exc)
        self.state, self._done_at = "station", t

    def estimate(self, t: float) -> RelativeEstimate:
        """The current correction as a relative estimate."""
        cov = self.corrections[-1].covariance if self.corrections else (0.0, 0.0, 0.0, 0.0)
        return RelativeEstimate(t, self.correction[0], self.correction[1], cov)

"""The FV flying follow-the-leader in closed loop on its own relative estimate.

The behaviour hands the onboard code exactly what a real FV would have: its
own DR, the LV's status reports that made it through the channel, and its own
range results. It feeds them to the chosen estimator, asks it for the
correction to add to the LV's reported position, and lets
:class:`coopnav.planner.FtlFollower` (Fig. 59) decide. Estimators:

* ``none``: no correction; the carrot's offset grows by Eq. 27 from the start;
* ``closed-form``: the thesis's two-point correction from ranges at TPs,
  flown when a range check fails; Eq. 27 from the last correction;
* ``ekf`` and ``factor-graph`` (iSAM2, the default): every range check is a
  correction, and the carrot's offset carries the estimate's own uncertainty
  (``offset_sigmas``) instead of Eq. 27's worst case.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from coopnav import validate
from coopnav.estimators import registry
from coopnav.estimators.closed_form import ClosedFormConfig, ClosedFormEstimator
from coopnav.estimators.protocol import Estimator, Pair
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.planner import FollowerConfig, FtlFollower
from sim.acoustics import Delivery
from sim.behaviours import Command, Modem

EstimatorChoice = Literal["none", "closed-form", "ekf", "factor-graph"]
#: The estimate is refreshed at least this often between ranges (s): it moves only as DR carries
#: the estimated heading error forward, far slower than the control period.
_REFRESH_S = 10.0


@dataclass(frozen=True, slots=True)
class FtlFollowerConfig:
    """Settings of the closed-loop FTL follower.

    Attributes:
        leader: The LV's name.
        estimator: Which onboard estimator corrects the LV's reports.
        follower: The FV's FTL state machine and planner settings.
        min_baseline_m: Closed form: TPs at least this far apart make a correction.
    """

    leader: str = "lv"
    estimator: EstimatorChoice = "factor-graph"
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    min_baseline_m: float = 20.0

    def __post_init__(self) -> None:
        validate.positive("min_baseline_m", self.min_baseline_m, "m")


def make_estimator(choice: EstimatorChoice, pair: Pair, min_baseline_m: float) -> Estimator | None:
    """The onboard estimator for a choice (``None`` for ``"none"``).

    Args:
        choice: The estimator.
        pair: The FV and the LV.
        min_baseline_m: The closed form's least TP baseline.

    Returns:
        A fresh estimator.
    """
    if choice == "none":
        return None
    if choice == "closed-form":
        return ClosedFormEstimator(ClosedFormConfig(pair=pair, min_baseline_m=min_baseline_m))
    return registry.make_estimator("ekf" if choice == "ekf" else "fg-isam2", pair)


class FtlFollowerBehaviour:
    """The FV's FTL behaviour with its onboard estimator (see the module docstring).

    Attributes:
        name: The FV's name.
        config: Its settings.
        follower: The state machine.
        estimator: The onboard estimator (``None`` for ``"none"``).
        state: The state machine's state.
        outputs: Estimates for the mission log.
        correction: The correction in use.
    """

    def __init__(self, name: str, config: FtlFollowerConfig) -> None:
        """Create the behaviour.

        Args:
            name: The FV's name.
            config: Its settings.
        """
        self.name = name
        self.config = config
        self.follower = FtlFollower(name, config.leader, config.follower)
        self.estimator = make_estimator(config.estimator, Pair(fv=name, lv=config.leader), config.min_baseline_m)
        self.state: str = self.follower.state
        self.outputs: list[Message] = []
        self.correction: RelativeEstimate | None = None
        self._refreshed = -math.inf
        self._odometer = {"lv": 0.0, "fv": 0.0}
        self._at_correction = {"lv": 0.0, "fv": 0.0}
        self._last: dict[str, tuple[float, float]] = {}
        self._corrections_seen = 0

    def update(self, t: float, nav: NavSample, inbox: Sequence[Delivery], modem: Modem) -> Command:
        """One control tick: feed the estimator, refresh the correction, step the state machine.

        Args:
            t: Time (s).
            nav: The FV's DR sample.
            inbox: Delivered messages.
            modem: The FV's modem.

        Returns:
            The command.
        """
        report, range_m = self._receive(nav, inbox)
        self._refresh(t, range_m is not None)
        action = self.follower.step(t, nav, report, self.correction, self._distances(), range_m)
        if action.request_status:
            modem.request_status(self.config.leader)
        if action.request_range:
            modem.request_range(self.config.leader)
        self.state = action.state
        return Command(action.waypoint, action.speed)

    def _receive(self, nav: NavSample, inbox: Sequence[Delivery]) -> tuple[StatusReport | None, float | None]:
        est = self.estimator
        if est is not None:
            est.add(nav)
        self._travel("fv", nav.north, nav.east)
        report: StatusReport | None = None
        range_m: float | None = None
        for msg in inbox:
            if isinstance(msg, StatusReport) and msg.vehicle == self.config.leader:
                report = msg if report is None or msg.t_sent >= report.t_sent else report
                self._travel("lv", msg.north, msg.east)
            elif isinstance(msg, RangeMeasurement) and self.name in (msg.src, msg.dst):
                range_m = msg.range_m
            else:
                continue
            if est is not None:
                est.add(msg)
        return report, range_m

    def _travel(self, who: str, north: float, east: float) -> None:
        last = self._last.get(who)
        if last is not None:
            self._odometer[who] += math.hypot(north - last[0], east - last[1])
        self._last[who] = (north, east)

    def _refresh(self, t: float, ranged: bool) -> None:
        est = self.estimator
        if est is None or (not ranged and t - self._refreshed < _REFRESH_S):
            return
        self.correction = est.estimate(t)
        self._refreshed = t
        self.outputs.append(self.correction)
        if isinstance(est, ClosedFormEstimator) and len(est.corrections) > self._corrections_seen:
            self._corrections_seen = len(est.corrections)
            self._at_correction = dict(self._odometer)

    def _distances(self) -> tuple[float, float]:
        """Distances since the last correction for Eq. 27 (0 when every range corrects)."""
        if self.config.estimator in ("ekf", "factor-graph"):
            return (0.0, 0.0)
        return (self._odometer["lv"] - self._at_correction["lv"], self._odometer["fv"] - self._at_correction["fv"])

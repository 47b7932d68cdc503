"""The FV's onboard follow-the-leader controller: messages in, action out.

One call per control tick hands the controller what a real FV has: its own DR
(:class:`~coopnav.messages.NavSample`) and whatever the modem delivered since
the last tick (the LV's status reports, its own ranges to the LV, and the
status reports of other vehicles, which the follower keeps clear of: in a
formation the other followers of the same LV tell it of their plans in the LV's
DR frame, :mod:`coopnav.planner.neighbours`; anything else is ignored). The
controller feeds the estimator, refreshes the correction it adds to the LV's
reports, and steps :class:`~coopnav.planner.FtlFollower` (thesis Fig. 59); the
caller flies the waypoint and speed and sends the requests the action asks for::

    ctl = OnboardController(OnboardConfig(vehicle="fv", leader="lv", estimator="ekf"))
    action = ctl.step(t, nav, inbox)

The estimator is looked up by registry name (:mod:`coopnav.estimators.registry`)
and used only through :class:`~coopnav.estimators.protocol.Estimator`, so any
registered onboard estimator works here. The carrot's offset allows for DR drift
by Eq. 27 over the distances both vehicles travelled since the estimate last took
in a range (since the oldest range its correction rests on, for an estimator that
says so: :class:`~coopnav.estimators.protocol.DatesItsFix`), unless the estimator's covariance already grows with travel
(:attr:`~coopnav.estimators.registry.EstimatorSpec.drift_in_covariance`): then
the planner's ``offset_sigmas`` of that covariance are the allowance, and Eq. 27's
distances are zero. With no estimator they run from the start.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from coopnav import limits, validate
from coopnav.comms import FrameFormat, frame_format
from coopnav.errors import CodecError, ConfigError, MessageError
from coopnav.estimators import registry
from coopnav.estimators.parts import OdometryNoise
from coopnav.estimators.protocol import DatesItsFix, Estimator, Pair
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.models.drift import DriftPrior
from coopnav.odometer import Odometer
from coopnav.planner import FollowerAction, FollowerState, FtlFollower, FtlFollowerConfig

__all__ = [
    "DEFAULT_REFRESH_S",
    "OnboardConfig",
    "OnboardController",
    "check_estimator",
    "onboard_estimators",
    "with_frame_rounding",
    "with_known_start",
]

#: Default longest time between two estimate refreshes when no range arrives (s): between ranges
#: the estimate moves only as DR carries the estimated heading error forward, far slower than a
#: control period, so asking every tick would only cost CPU.
DEFAULT_REFRESH_S = 10.0


def onboard_estimators() -> tuple[str, ...]:
    """The registered estimators that can run onboard (every one not ``offline_only``)."""
    return tuple(n for n in registry.names() if not registry.spec(n).offline_only)


def check_estimator(name: str | None, config: Any = None) -> None:
    """Check an onboard estimator choice (``None``: no estimator) and its settings.

    Args:
        name: A registry name, or ``None``.
        config: Its config (an instance of the name's ``config_type``), or ``None`` for the defaults.

    Raises:
        ConfigError: If the name is not a registered onboard estimator, or the config
            does not fit it.
    """
    choices = f"choose one of {', '.join(map(repr, onboard_estimators()))}, or none"
    if name is None:
        if config is not None:
            raise ConfigError(f"estimator_config={config!r} is given with no estimator; name one or drop it")
        return
    if name not in registry.names():
        raise ConfigError(f"estimator={name!r} is unknown; {choices}")
    spec = registry.spec(name)
    if spec.offline_only:
        raise ConfigError(f"estimator={name!r} only runs offline (a batch solve per estimate); {choices}")
    if config is not None and not isinstance(config, spec.config_type):
        raise ConfigError(
            f"estimator_config is a {type(config).__name__}; estimator {name!r} takes a {spec.config_type.__name__}"
        )


@dataclass(frozen=True, slots=True)
class OnboardConfig:
    """Settings of the onboard controller.

    Attributes:
        vehicle: This FV's name (``NavSample.vehicle``).
        leader: The LV's name (``StatusReport.vehicle``).
        estimator: The onboard estimator's registry name, or ``None`` to follow the
            LV's reports uncorrected (Eq. 27's allowance from the start).
        estimator_config: Its config (the name's ``config_type``; its ``pair`` is set
            from ``vehicle`` and ``leader``), or ``None`` for the registry's defaults.
        follower: The FTL state machine's and carrot planner's settings.
        refresh_s: Refresh the estimate at least this often between ranges (s, > 0);
            every range refreshes it at once.
        frame: The modem frame format the LV's reports arrive in
            (:mod:`coopnav.comms.formats`); a packed format's rounding is added to the
            estimator's noise on each increment of a track known from reports
            (:func:`with_frame_rounding`).
        start_offset_sigma_m: What the mission knows of the LV's DR origin relative to the
            FV's (m, one sigma each axis), e.g. both GPS-fixed at the surface before the
            dive: it replaces the estimator prior's ``offset_sigma_m`` (a 100 m default
            for logs whose starts nobody recorded). ``None`` keeps the config's.
        followers: Vehicles that follow this FV (a convoy): their reports are in its own DR
            frame (:class:`~coopnav.planner.FtlFollower`'s ``followers``).
    """

    vehicle: str = "fv"
    leader: str = "lv"
    estimator: str | None = "fg-isam2"
    estimator_config: Any = None
    follower: FtlFollowerConfig = field(default_factory=FtlFollowerConfig)
    refresh_s: float = DEFAULT_REFRESH_S
    frame: str = "float64"
    start_offset_sigma_m: float | None = None
    followers: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.vehicle or not self.leader or self.vehicle == self.leader:
            raise ConfigError(f"vehicle={self.vehicle!r}, leader={self.leader!r}: name two different vehicles")
        try:
            frame_format(self.frame)
        except CodecError as e:
            raise ConfigError(f"frame: {e}") from None
        check_estimator(self.estimator, self.estimator_config)
        if not isinstance(self.follower, FtlFollowerConfig):
            raise ConfigError(f"follower={self.follower!r} is not an FtlFollowerConfig; give FtlFollowerConfig(...)")
        validate.positive("refresh_s", self.refresh_s, "s")
        if self.start_offset_sigma_m is not None:
            validate.positive("start_offset_sigma_m", self.start_offset_sigma_m, "m", limits.DISTANCE_M)


def with_frame_rounding(config: Any, fmt: FrameFormat) -> Any:
    """An estimator config whose report-track noise also holds a frame format's rounding.

    Each increment of a track known from reports spans two reported positions, each
    rounded independently, so ``2 sigma_q**2`` joins ``report_sigma_m**2``. The rounding
    is taken at the fastest speed the format carries (its time step moves the position
    along track), a bound whatever the LV flies. A config without
    :class:`~coopnav.estimators.parts.OdometryNoise` (the closed form) and an exact
    format are returned as they are.

    Args:
        config: The estimator's resolved config.
        fmt: The reports' frame format.

    Returns:
        The config, its ``odometry.report_sigma_m`` widened where that applies.
    """
    odometry = getattr(config, "odometry", None)
    if not fmt.packed or not isinstance(odometry, OdometryNoise):
        return config
    rounding = math.sqrt(2.0) * fmt.position_sigma_m(fmt.speed.largest)
    widened = dataclasses.replace(odometry, report_sigma_m=math.hypot(odometry.report_sigma_m, rounding))
    return dataclasses.replace(config, odometry=widened)


def with_known_start(config: Any, offset_sigma_m: float | None) -> Any:
    """An estimator config whose prior holds what the mission knows of the LV's start (``None``: as it is).

    Args:
        config: The estimator's resolved config.
        offset_sigma_m: One-sigma of the LV's DR origin relative to the FV's (m), or ``None``.

    Returns:
        The config, its ``prior.offset_sigma_m`` replaced where it has a
        :class:`~coopnav.models.drift.DriftPrior`.
    """
    prior = getattr(config, "prior", None)
    if offset_sigma_m is None or not isinstance(prior, DriftPrior):
        return config
    return dataclasses.replace(config, prior=dataclasses.replace(prior, offset_sigma_m=offset_sigma_m))


class OnboardController:
    """The FV's estimator and FTL follower behind one :meth:`step` (see the module docstring).

    Attributes:
        config: Its settings.
        follower: The FTL state machine (its request counters and ``lv_estimate``).
        estimator: The onboard estimator (``None`` without one).
        correction: The correction in use (``None`` until the first refresh, and
            always without an estimator).
        refreshed: Whether the last step refreshed :attr:`correction` (worth logging).
    """

    def __init__(self, config: OnboardConfig | None = None) -> None:
        """Make the estimator and the follower; the follower starts in ``await_status``.

        Args:
            config: Settings; the defaults if ``None``.
        """
        self.config = OnboardConfig() if config is None else config
        cfg = self.config
        self.follower = FtlFollower(cfg.vehicle, cfg.leader, cfg.follower, cfg.followers)
        self.estimator: Estimator | None = None
        self._drift_in_covariance = False
        if cfg.estimator is not None:
            spec = registry.spec(cfg.estimator)
            resolved = spec.resolve(Pair(fv=cfg.vehicle, lv=cfg.leader), cfg.estimator_config)
            resolved = with_frame_rounding(resolved, frame_format(cfg.frame))
            self.estimator = spec.build(with_known_start(resolved, cfg.start_offset_sigma_m))
            self._drift_in_covariance = spec.drift_in_covariance
        self.correction: RelativeEstimate | None = None
        self.refreshed = False
        self._t: float | None = None
        self._refreshed_t = -math.inf
        self._odometer = Odometer()
        self._ranges_seen = 0

    @property
    def state(self) -> FollowerState:
        """The follower's state."""
        return self.follower.state

    @property
    def distances_m(self) -> tuple[float, float]:
        """``(lv_m, fv_m)`` for Eq. 27: travelled since the estimate last took in a range.

        Zero when the estimator's covariance carries the drift itself; from the
        start without an estimator. For an estimator that dates its correction
        (:class:`~coopnav.estimators.protocol.DatesItsFix`), since the oldest range
        that correction rests on: the drift since then is in it (the closed form
        solves from the window's longest baseline, a range up to ``window_s`` old).
        """
        if self._drift_in_covariance:
            return (0.0, 0.0)
        est = self.estimator
        fixed = est.fix_time() if isinstance(est, DatesItsFix) else None
        if fixed is not None:
            return self._odometer.since(fixed)
        return self._odometer.since_mark()

    def step(self, t: float, nav: NavSample, inbox: Iterable[Message] = ()) -> FollowerAction:
        """One control tick: feed the estimator, refresh the correction, step the follower.

        Args:
            t: The tick's time (s, finite, not before the previous tick).
            nav: This FV's DR sample.
            inbox: What the modem delivered since the last tick, in order of arrival.

        Returns:
            The follower's action: fly its waypoint at its speed, send the requests it asks for.

        Raises:
            MessageError: If ``t`` goes backwards or ``nav`` is another vehicle's.
        """
        # Checked before the estimator sees anything, so a refused tick leaves it untouched.
        if not math.isfinite(t) or (self._t is not None and t < self._t):
            raise MessageError(f"step time t={t!r} is not finite or precedes the last step t={self._t!r}")
        if nav.vehicle != self.config.vehicle:
            raise MessageError(f"NavSample.vehicle={nav.vehicle!r} is not this vehicle {self.config.vehicle!r}")
        self._t = t
        heard: list[StatusReport] = []
        report, range_m = self._receive(nav, inbox, heard)
        self._refresh(t, ranged=range_m is not None)
        return self.follower.step(t, nav, report, self.correction, self.distances_m, range_m, heard)

    def _receive(
        self, nav: NavSample, inbox: Iterable[Message], heard: list[StatusReport]
    ) -> tuple[StatusReport | None, float | None]:
        """Feed the estimator; the newest LV report and the last range of the tick (others' reports to ``heard``)."""
        est = self.estimator
        if est is not None:
            est.add(nav)
        self._odometer.move("fv", nav.t, nav.north, nav.east)
        me, lv = self.config.vehicle, self.config.leader
        report: StatusReport | None = None
        range_m: float | None = None
        for msg in inbox:
            if isinstance(msg, StatusReport) and msg.vehicle == lv:
                # Reports can overtake each other in the channel: plan on the newest sent.
                report = msg if report is None or msg.t_sent >= report.t_sent else report
                self._odometer.move("lv", msg.t_sent, msg.north, msg.east)
            elif isinstance(msg, StatusReport) and msg.vehicle != me:
                heard.append(msg)  # not the LV's track: the estimator never sees it
                continue
            elif isinstance(msg, RangeMeasurement) and me in (msg.src, msg.dst):
                range_m = msg.range_m
            else:
                continue
            if est is not None:
                est.add(msg)
        return report, range_m

    def _refresh(self, t: float, *, ranged: bool) -> None:
        self.refreshed = False
        est = self.estimator
        if est is None or (not ranged and t - self._refreshed_t < self.config.refresh_s):
            return
        self.correction = est.estimate(t)
        self._refreshed_t = t
        self.refreshed = True
        # A range taken in is a new fix for Eq. 27 (for the closed form: a solved correction).
        if est.ranges_used > self._ranges_seen:
            self._ranges_seen = est.ranges_used
            self._odometer.mark()

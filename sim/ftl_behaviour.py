"""The FV flying follow-the-leader in closed loop: :class:`coopnav.onboard.OnboardController` in the simulator.

The controller gets exactly what a real FV would have: its own DR, the LV's
status reports that made it through the channel, and its own range results.
This module only adapts the simulated vehicle to it: the ``[vehicle.ftl]``
table of a scenario, the channel's deliveries in, the action's requests out
through the vehicle's modem and its waypoint and speed to the guidance.
Estimators are registry names (:mod:`coopnav.estimators.registry`), or
``"none"`` (the carrot's offset grows by Eq. 27 from the start).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from coopnav.errors import ConfigError
from coopnav.io.estimatorfile import estimator_config_from_table
from coopnav.messages import Message, NavSample, Point2, StatusRequest
from coopnav.onboard import OnboardConfig, OnboardController, check_estimator
from coopnav.planner import FtlFollowerConfig
from coopnav.planner.convoy import Slot, in_leader_frame, slotted_plan
from coopnav.planner.relay import FollowerRelay, RelayConfig, followers_plan
from sim.acoustics import Delivery
from sim.behaviours import Command, Modem

#: How a scenario file says "no estimator" (TOML has no null).
NO_ESTIMATOR = "none"


@dataclass(frozen=True, slots=True)
class FtlBehaviourConfig:
    """The ``[vehicle.ftl]`` table: an :class:`~coopnav.onboard.OnboardConfig` as a scenario file spells it.

    The FV's own name is the vehicle's, and ``"none"`` stands for no estimator.

    Attributes:
        leader: The LV's name.
        estimator: An onboard estimator's registry name, or ``"none"``.
        estimator_config: Its config (``[vehicle.ftl.estimator_config]``: the keys of
            the estimator's config class, see :func:`ftl_estimator_config`),
            or ``None`` for the registry's defaults.
        follower: The FV's FTL state machine and planner settings.
        start_offset_sigma_m: What the mission knows of the LV's start relative to the
            FV's (m; :attr:`coopnav.onboard.OnboardConfig.start_offset_sigma_m`).
        followers: Vehicles that follow this FV (a convoy): it answers their status
            requests and tells them, in its own DR frame, of the waypoint it steers to and
            then its slotted plan (its leader's waypoints moved ``d_min_m + safety_margin_m``
            astern and ``starboard_m`` abeam) whenever their prediction of it is off
            (:class:`coopnav.planner.relay.FollowerRelay`).
        neighbours: Vehicles it tells the same in its leader's DR frame, so that they keep
            clear of it (:mod:`coopnav.planner.neighbours`): other followers of the same
            leader (a formation), or the leader itself when that is a follower (a convoy,
            whose frame that is).
        relay: When it tells its followers and neighbours (``[vehicle.ftl.relay]``).
    """

    leader: str = "lv"
    estimator: str = "fg-isam2"
    estimator_config: Any = None
    follower: FtlFollowerConfig = field(default_factory=FtlFollowerConfig)
    start_offset_sigma_m: float | None = None
    followers: tuple[str, ...] = ()
    neighbours: tuple[str, ...] = ()
    relay: RelayConfig = field(default_factory=RelayConfig)

    def __post_init__(self) -> None:
        check_estimator(self._estimator_name(), self.estimator_config)
        if self.leader in self.followers:
            raise ConfigError(f"followers={self.followers!r} include the leader {self.leader!r}; follow one way")
        both = set(self.followers) & set(self.neighbours)
        if both:
            raise ConfigError(f"{sorted(both)} are both followers and neighbours; a vehicle follows or flies beside")

    def _estimator_name(self) -> str | None:
        return None if self.estimator == NO_ESTIMATOR else self.estimator

    def onboard(self, vehicle: str, frame: str = "float64") -> OnboardConfig:
        """The controller's settings for the FV called ``vehicle``, its reports arriving in ``frame``."""
        return OnboardConfig(vehicle=vehicle, leader=self.leader, estimator=self._estimator_name(),
                             estimator_config=self.estimator_config, follower=self.follower,
                             frame=frame, start_offset_sigma_m=self.start_offset_sigma_m,
                             followers=self.followers)  # fmt: skip


def pop_estimator_configs(data: Mapping[str, Any]) -> tuple[Mapping[str, Any], dict[int, object]]:
    """Take the ``[vehicle.ftl.estimator_config]`` tables out of a scenario's table.

    Which class such a table fills depends on the estimator named beside it, so
    it is read after the scenario is (:func:`ftl_estimator_config`).

    Args:
        data: A scenario's top-level table.

    Returns:
        The table without them, and vehicle index -> its estimator config table.
    """
    vehicles = data.get("vehicle")
    if not isinstance(vehicles, list):
        return data, {}
    taken: dict[int, object] = {}
    kept: list[object] = []
    for i, vehicle in enumerate(vehicles):
        ftl = vehicle.get("ftl") if isinstance(vehicle, Mapping) else None
        if isinstance(ftl, Mapping) and "estimator_config" in ftl:
            taken[i] = ftl["estimator_config"]
            kept.append({**vehicle, "ftl": {k: v for k, v in ftl.items() if k != "estimator_config"}})
        else:
            kept.append(vehicle)
    return {**data, "vehicle": kept}, taken


def ftl_estimator_config(estimator: str, table: object, where: str) -> Any:
    """The named estimator's config from its ``[vehicle.ftl.estimator_config]`` table.

    Args:
        estimator: The registry name beside the table.
        table: The table.
        where: Its path in the file, for messages.

    Returns:
        An instance of the estimator's config class
        (:func:`coopnav.io.estimatorfile.estimator_config_from_table`).

    Raises:
        ConfigError: With ``estimator = "none"``, or naming the key the class rejects.
    """
    if estimator == NO_ESTIMATOR:
        raise ConfigError(f"{where}: estimator is 'none'; name an estimator or drop the table")
    return estimator_config_from_table(estimator, table, where)


class FtlFollowerBehaviour:
    """The FV's FTL behaviour: the onboard controller on the simulated vehicle.

    Attributes:
        name: The FV's name.
        config: Its ``[vehicle.ftl]`` settings.
        controller: The onboard controller (its follower, estimator and correction).
        state: The follower's state.
        outputs: Estimates for the mission log (one per refresh).
    """

    def __init__(self, name: str, config: FtlBehaviourConfig, frame: str = "float64") -> None:
        """Create the behaviour.

        Args:
            name: The FV's name.
            config: Its settings.
            frame: The modem's frame format (the scenario's ``modem.frame``).
        """
        self.name = name
        self.config = config
        self.controller = OnboardController(config.onboard(name, frame))
        planner = config.follower.ftl
        self.slot = Slot(astern_m=planner.clearance_m, starboard_m=planner.starboard_m)
        self.relay = FollowerRelay(name, config.followers, config.relay) if config.followers else None
        self.beside = FollowerRelay(name, config.neighbours, config.relay) if config.neighbours else None
        self.state: str = self.controller.state
        self.outputs: list[Message] = []

    def update(self, t: float, nav: NavSample, inbox: Sequence[Delivery], modem: Modem) -> Command:
        """One control tick of the controller on what the channel delivered.

        Args:
            t: Time (s).
            nav: The FV's DR sample.
            inbox: Delivered messages.
            modem: The FV's modem.

        Returns:
            The command.
        """
        ctl = self.controller
        action = ctl.step(t, nav, inbox)
        if ctl.refreshed and ctl.correction is not None:
            self.outputs.append(ctl.correction)
        if action.request_status:
            modem.request_status(self.config.leader)
        if action.request_range:
            modem.request_range(self.config.leader)
        self.state = action.state
        self._serve(t, nav, action.waypoint, action.speed, inbox, modem)
        return Command(action.waypoint, action.speed)

    def _serve(
        self, t: float, nav: NavSample, waypoint: Point2, speed: float, inbox: Sequence[Delivery], modem: Modem
    ) -> None:
        """Tell its followers (own frame) and neighbours (the leader's frame) what it commands."""
        belief = self.controller.follower.belief
        if belief is None:
            return  # until its leader has reported, it has no plan to give (the requests are retried)
        correction = self.controller.correction
        slotted = slotted_plan(belief, correction, self.slot)
        plan = followers_plan((nav.north, nav.east), waypoint, speed, slotted, self.config.relay.tolerance_m,
                              self.controller.follower.track)  # fmt: skip
        if self.relay is not None:
            requests = [m for m in inbox if isinstance(m, StatusRequest) and m.dst == self.name]
            for dst, report in self.relay.step(t, nav, plan, requests).reports:
                modem.send_status(report, dst)
        if self.beside is not None:
            nav_l, plan_l = in_leader_frame(nav, plan, correction)
            for dst, report in self.beside.step(t, nav_l, plan_l, ()).reports:
                modem.send_status(report, dst)

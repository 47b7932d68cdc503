"""The simulation loop: true motion, DR, the acoustic channel and the behaviours.

Each vehicle steers by its own DR: the behaviour's command is turned into a
heading by LOS guidance on the DR position, and the vehicle's autopilot holds
that heading on its (biased) compass and that speed on its (scaled) speed
sensor, so the true motion carries exactly the errors the DR does not know
about. Every random number comes from one generator seeded by the scenario,
so a scenario and a seed always give the same log.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from coopnav.messages import CommsEvent, GroundTruth, Message, NavSample, StatusReport, WaypointCommand
from sim.acoustics import AcousticChannel, Delivery, Kinematics, Packet
from sim.behaviours import Behaviour, Command, LeaderBehaviour
from sim.ftl_behaviour import FtlFollowerBehaviour
from sim.guidance import los_heading
from sim.navigation import DeadReckoner, steady_error_rate_percent_dt
from sim.ranging import RangingSchedule
from sim.scenario import Scenario, VehicleConfig
from sim.tp_follower import TestPointFollower
from sim.vehicle import VehicleState, step

Sink = Callable[[Message], None]


class _IdleBehaviour:
    """Holds its start position (a parked vehicle or a fixed node)."""

    def __init__(self) -> None:
        self.state = "idle"
        self.outputs: list[Message] = []

    def update(self, t: float, nav: NavSample, inbox: object, modem: object) -> Command:
        return Command((nav.north, nav.east), 0.0)


@dataclass(slots=True)
class _VehicleModem:
    """One vehicle's modem driver over the shared channel."""

    name: str
    channel: AcousticChannel
    now: float = 0.0

    def _send(self, packet: Packet, dst: str, report: StatusReport | None = None) -> bool:
        return self.channel.send(packet, self.name, dst, self.now, report)

    def request_status(self, dst: str) -> bool:
        return self._send("status_request", dst)

    def request_range(self, dst: str) -> bool:
        return self._send("range", dst)

    def send_status(self, report: StatusReport, dst: str) -> bool:
        return self._send("status", dst, report)


@dataclass(slots=True)
class _Vehicle:
    cfg: VehicleConfig
    state: VehicleState
    dr: DeadReckoner
    behaviour: Behaviour
    modem: _VehicleModem
    command: Command
    inbox: list[Delivery] = field(default_factory=list)
    odometer_m: float = 0.0
    legs_logged: int = 0


@dataclass(frozen=True, slots=True)
class VehicleSummary:
    """How one vehicle's DR did over the run.

    Attributes:
        name: The vehicle.
        distance_m: Distance travelled (true).
        dr_error_m: Final distance between DR and truth.
        error_rate_percent_dt: ``dr_error_m`` as a percentage of ``distance_m``.
        configured_rate_percent_dt: The steady rate the configured bias and speed
            scale error give on a long straight leg.
    """

    name: str
    distance_m: float
    dr_error_m: float
    error_rate_percent_dt: float
    configured_rate_percent_dt: float


def _behaviour(v: VehicleConfig, scenario: Scenario) -> Behaviour:
    if v.role == "leader":
        assert v.leader is not None
        return LeaderBehaviour(v.name, scenario.mission_of(v), v.leader.followers, v.guidance.arrival_radius_m,
                               report_on_waypoint_change=v.leader.report_on_waypoint_change)  # fmt: skip
    if v.role == "test-points":
        assert v.test_points is not None
        return TestPointFollower(v.name, v.test_points, v.dynamics.depth_m)
    if v.role == "ftl":
        assert v.ftl is not None
        return FtlFollowerBehaviour(v.name, v.ftl, scenario.modem.frame)
    return _IdleBehaviour()


class Simulation:
    """A scenario being simulated."""

    def __init__(self, scenario: Scenario) -> None:
        """Set up every vehicle, the channel and the one generator.

        Args:
            scenario: The scenario (with the seed and duration to use).
        """
        self.scenario = scenario
        self.rng = np.random.default_rng(scenario.simulation.seed)
        self.channel = AcousticChannel(scenario.modem, self.rng, [v.name for v in scenario.vehicle])
        self.vehicles: list[_Vehicle] = []
        for v in scenario.vehicle:
            heading = math.radians(v.heading_deg)
            state = VehicleState.start(v.dynamics, v.start[0], v.start[1], heading)
            dr = DeadReckoner(v.nav_error, v.start[0], v.start[1], self.rng, heading0=heading)
            here = (v.start[0], v.start[1])
            self.vehicles.append(
                _Vehicle(v, state, dr, _behaviour(v, scenario), _VehicleModem(v.name, self.channel), Command(here, 0.0))
            )
        self.t = 0.0
        self._by_name = {v.cfg.name: v for v in self.vehicles}
        self.ranging = [(self._by_name[p.vehicle], RangingSchedule(p)) for p in scenario.ranging_plans()]

    def nav_sample(self, v: _Vehicle) -> NavSample:
        """What vehicle ``v``'s navigation system reports now."""
        return NavSample(
            self.t, v.cfg.name, v.dr.north, v.dr.east, v.state.depth, v.dr.measured_heading, v.dr.measured_speed
        )

    def truth(self, v: _Vehicle) -> GroundTruth:
        """Vehicle ``v``'s true pose now."""
        s = v.state
        return GroundTruth(self.t, v.cfg.name, s.north, s.east, s.depth, s.heading)

    def run(
        self,
        sink: Sink,
        progress: Callable[[float], None] | None = None,
        on_log_tick: Callable[[Simulation], None] | None = None,
    ) -> list[VehicleSummary]:
        """Run to the scenario's duration, handing every record to ``sink`` in time order.

        Args:
            sink: Receives each record as it happens.
            progress: Called with the simulated seconds done, about once per simulated minute.
            on_log_tick: Called at every log period (for reports).

        Returns:
            One DR summary per vehicle.
        """
        sim = self.scenario.simulation
        dt, n_steps = sim.dt_s, round(sim.duration_s / sim.dt_s)
        control_every, log_every = sim.every(sim.control_period_s), sim.every(sim.log_period_s)
        progress_every = max(1, round(60.0 / dt))
        self._log_tick(sink, on_log_tick)
        self._ping()  # a ping due at 0 goes at 0: the channel starts it at its queueing time
        for k in range(1, n_steps + 1):
            control = (k - 1) % control_every == 0
            for v in self.vehicles:
                if control:
                    self._decide(v, sink)
                self._move(v, dt)
            self.t = k * dt
            self._ping()
            self._communicate(sink)
            if k % log_every == 0:
                self._log_tick(sink, on_log_tick)
            if progress is not None and k % progress_every == 0:
                progress(self.t)
        return [self._summary(v) for v in self.vehicles]

    # --- one step -------------------------------------------------------------------------------
    def _decide(self, v: _Vehicle, sink: Sink) -> None:
        v.modem.now = self.t
        inbox, v.inbox = v.inbox, []
        command = v.behaviour.update(self.t, self.nav_sample(v), inbox, v.modem)
        if command.waypoint != v.command.waypoint or command.speed != v.command.speed:
            wp = command.waypoint
            sink(WaypointCommand(self.t, v.cfg.name, wp[0], wp[1], command.speed, v.behaviour.state))
        v.command = command
        for record in v.behaviour.outputs:
            sink(record)
        v.behaviour.outputs.clear()
        legs = getattr(v.behaviour, "legs_completed", 0)
        while v.legs_logged < legs:
            v.legs_logged += 1
            self.channel.note_leg_completed(v.cfg.name, v.legs_logged, self.t)

    def _move(self, v: _Vehicle, dt: float) -> None:
        cmd, dr, state = v.command, v.dr, v.state
        here = (dr.north, dr.east)
        start = cmd.track_from if cmd.track_from is not None else here
        heading = los_heading(dr.north, dr.east, start, cmd.waypoint, v.cfg.guidance.lookahead_m)
        # The autopilot holds the commanded heading on its compass and the speed on its
        # speed sensor; the truth follows what those sensors get wrong.
        true_heading = heading - dr.bias
        true_speed = cmd.speed / (1.0 + dr.config.speed_scale_error)
        north0, east0 = state.north, state.east
        step(state, v.cfg.dynamics, true_heading, true_speed, dt)
        v.odometer_m += math.hypot(state.north - north0, state.east - east0)
        dr.step(state.heading, state.speed, dt)

    def _ping(self) -> None:
        """Queue the scheduled pings now due (checked every step: slots need not be control ticks)."""
        for v, schedule in self.ranging:
            v.modem.now = self.t
            for dst in schedule.due(self.t):
                v.modem.request_range(dst)

    def _communicate(self, sink: Sink) -> None:
        kin = {
            v.cfg.name: Kinematics(
                v.state.north, v.state.east, v.state.depth,
                v.state.speed * math.cos(v.state.heading), v.state.speed * math.sin(v.state.heading),
            )
            for v in self.vehicles
        }  # fmt: skip
        deliveries = self.channel.advance(self.t, kin)
        by_name = self._by_name
        events: list[CommsEvent] = self.channel.events
        for event in events:
            sink(event)
        for recipient, msg in deliveries:
            by_name[recipient].inbox.append(msg)
            sink(msg)
        del self.channel.events[:]

    def _log_tick(self, sink: Sink, on_log_tick: Callable[[Simulation], None] | None) -> None:
        for v in self.vehicles:
            sink(self.truth(v))
            sink(self.nav_sample(v))
        if on_log_tick is not None:
            on_log_tick(self)

    def _summary(self, v: _Vehicle) -> VehicleSummary:
        err = math.hypot(v.dr.north - v.state.north, v.dr.east - v.state.east)
        rate = 100.0 * err / v.odometer_m if v.odometer_m > 0.0 else 0.0
        return VehicleSummary(v.cfg.name, v.odometer_m, err, rate, steady_error_rate_percent_dt(v.cfg.nav_error))

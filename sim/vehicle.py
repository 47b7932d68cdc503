"""Horizontal vehicle kinematics: first-order surge and heading with a turn-rate limit.

The simulator's vehicle is deliberately simple: the thesis's workbench only
needs a track that turns and speeds up like an AUV, not hydrodynamics. Surge
speed and heading each follow their command through a first-order lag; the
heading change per step is additionally capped by the turn-rate limit. Depth is
held constant.

Conventions are those of :mod:`coopnav.frames`: local NED, positions
``(north, east)`` in metres, headings in radians from north toward east.

Everything called once per simulation step works on plain Python floats with
the :mod:`math` module: the engine calls :func:`step` 72,000 times per vehicle
for a two-hour mission at 0.1 s, where a numpy call's overhead alone would blow
the per-step budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import wrap_scalar


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Manoeuvring limits and response of one vehicle.

    Attributes:
        min_speed_mps: Slowest commanded surge speed (commands below are raised to it).
        max_speed_mps: Fastest commanded surge speed (commands above are lowered to it).
        speed_time_constant_s: Time constant of the first-order surge response.
        max_turn_rate_dps: Largest heading rate the vehicle can turn at.
        heading_time_constant_s: Time constant of the first-order heading response
            that applies before the turn-rate limit.
        depth_m: The constant depth the vehicle holds.
    """

    min_speed_mps: float = 0.0
    max_speed_mps: float = 2.0
    speed_time_constant_s: float = 3.0
    max_turn_rate_dps: float = 12.0
    heading_time_constant_s: float = 1.5
    depth_m: float = 5.0

    def __post_init__(self) -> None:
        validate.non_negative("min_speed_mps", self.min_speed_mps, "m/s")
        validate.positive("max_speed_mps", self.max_speed_mps, "m/s", limits.SPEED_MPS)
        if self.min_speed_mps > self.max_speed_mps:
            raise ConfigError(
                f"min_speed_mps={self.min_speed_mps!r} m/s exceeds max_speed_mps={self.max_speed_mps!r} m/s; "
                "give min_speed_mps <= max_speed_mps"
            )
        validate.positive("speed_time_constant_s", self.speed_time_constant_s, "s")
        validate.positive("max_turn_rate_dps", self.max_turn_rate_dps, "deg/s")
        # A full turn in one second is far beyond any AUV; larger values are typos.
        validate.in_range("max_turn_rate_dps", self.max_turn_rate_dps, 0.0, 360.0, "deg/s")
        validate.positive("heading_time_constant_s", self.heading_time_constant_s, "s")
        validate.non_negative("depth_m", self.depth_m, "m", limits.DEPTH_M)

    @property
    def max_turn_rate_rps(self) -> float:
        """The turn-rate limit in radians per second."""
        return math.radians(self.max_turn_rate_dps)


@dataclass(slots=True)
class VehicleState:
    """The simulator's mutable state of one vehicle (records written out are immutable elsewhere).

    Attributes:
        t: Simulation time in seconds.
        north: Position north of the origin, metres.
        east: Position east of the origin, metres.
        heading: Heading in radians from north toward east, in ``[-pi, pi)``.
        speed: Surge speed through the water, m/s.
        depth: Depth, metres (positive down).
    """

    t: float = 0.0
    north: float = 0.0
    east: float = 0.0
    heading: float = 0.0
    speed: float = 0.0
    depth: float = 0.0

    @classmethod
    def start(
        cls, params: VehicleParams, north: float, east: float, heading: float, speed: float = 0.0, t: float = 0.0
    ) -> VehicleState:
        """A state at a start pose, at the vehicle's depth.

        Args:
            params: The vehicle, whose constant depth the state takes.
            north: Start position north, metres.
            east: Start position east, metres.
            heading: Start heading, radians (wrapped to ``[-pi, pi)``).
            speed: Start speed, m/s.
            t: Start time, seconds.

        Returns:
            The state.

        Raises:
            ConfigError: If a value is not finite or the speed is negative.
        """
        return cls(
            t=validate.finite("t", t, "s"),
            north=validate.finite("north", north, "m"),
            east=validate.finite("east", east, "m"),
            heading=wrap_scalar(validate.finite("heading", heading, "rad")),
            speed=validate.non_negative("speed", speed, "m/s"),
            depth=params.depth_m,
        )


def step(state: VehicleState, params: VehicleParams, heading_cmd: float, speed_cmd: float, dt: float) -> None:
    """Advance ``state`` by ``dt`` seconds toward the commanded heading and speed, in place.

    Speed: the command is clamped to ``[min_speed_mps, max_speed_mps]`` and the
    speed follows it with the exact discrete first-order update
    ``speed += (cmd - speed) * (1 - exp(-dt / tau))``, so the response does not
    depend on ``dt`` and cannot overshoot.

    Heading: the error to the command is taken the short way round. The heading
    change over the step is the same exact first-order update (for small ``dt``
    a rate of ``error / heading_time_constant_s``), capped at
    ``max_turn_rate * dt``.

    Position: integrated with the step's mean speed along its midpoint heading,
    which is second-order accurate on the arc the vehicle actually turns.

    Args:
        state: The vehicle's state, updated in place.
        params: The vehicle's limits and response.
        heading_cmd: Commanded heading, radians (any value; the short way is taken).
        speed_cmd: Commanded speed, m/s.
        dt: Step length in seconds, > 0 (not checked here: this is the hot loop).
    """
    cmd = speed_cmd
    if cmd < params.min_speed_mps:
        cmd = params.min_speed_mps
    elif cmd > params.max_speed_mps:
        cmd = params.max_speed_mps
    v0 = state.speed
    v1 = v0 + (cmd - v0) * (1.0 - math.exp(-dt / params.speed_time_constant_s))

    h0 = state.heading
    error = wrap_scalar(heading_cmd - h0)
    turn = error * (1.0 - math.exp(-dt / params.heading_time_constant_s))
    max_turn = math.radians(params.max_turn_rate_dps) * dt
    if turn > max_turn:
        turn = max_turn
    elif turn < -max_turn:
        turn = -max_turn

    distance = 0.5 * (v0 + v1) * dt
    mid = h0 + 0.5 * turn
    state.north += distance * math.cos(mid)
    state.east += distance * math.sin(mid)
    state.heading = wrap_scalar(h0 + turn)
    state.speed = v1
    state.t += dt

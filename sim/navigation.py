"""The dead-reckoning (DR) error model: a compass bias, speed-log scale error and noise.

Each vehicle dead-reckons from its compass heading and speed log. The measured
heading is ``true + bias(t) + noise`` where the bias is a constant plus a random
walk; the measured speed is ``true * (1 + scale) + noise``, never negative.
Integrating these instead of the truth is what makes the DR track drift, at
:func:`steady_error_rate_percent_dt` of the distance travelled on a straight leg.

Per-step work uses plain floats and :mod:`math` (see :mod:`sim.vehicle`).
Random numbers come only from the generator passed in, drawn in blocks so the
per-step cost stays low; a given seed and sequence of calls always gives the
same track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import wrap_scalar

#: sqrt(seconds per hour): a walk of x deg/sqrt(h) is radians(x) / 60 rad/sqrt(s).
_SQRT_S_PER_SQRT_H = math.sqrt(3600.0)

#: Standard normals used per noisy step: bias walk, heading noise, speed noise.
#: Always all three, so switching one source on leaves the others' draws unchanged.
_NORMALS_PER_STEP = 3

#: Steps' worth of normals drawn at once: big enough that the refill is negligible
#: per step, small enough (~150 kB as Python floats) to hold one per vehicle.
_BLOCK_STEPS = 1024


@dataclass(frozen=True, slots=True)
class NavErrorConfig:
    """The error sources of one vehicle's dead reckoning.

    Attributes:
        compass_bias_deg: Constant compass bias (measured minus true heading).
        bias_walk_deg_per_sqrt_h: Random-walk intensity of the compass bias: after
            ``T`` hours its standard deviation is this times ``sqrt(T)``.
        speed_scale_error: Fractional speed-log error, 0.01 = reads 1 % high; > -1.
        heading_noise_deg: Standard deviation of white heading noise, per sample.
        speed_noise_mps: Standard deviation of white speed noise, per sample.
    """

    compass_bias_deg: float = 0.0
    bias_walk_deg_per_sqrt_h: float = 0.0
    speed_scale_error: float = 0.0
    heading_noise_deg: float = 0.0
    speed_noise_mps: float = 0.0

    def __post_init__(self) -> None:
        validate.in_range("compass_bias_deg", self.compass_bias_deg, -180.0, 180.0, "deg")
        validate.non_negative(
            "bias_walk_deg_per_sqrt_h", self.bias_walk_deg_per_sqrt_h, "deg/sqrt(h)", limits.HEADING_WALK_DEG_PER_SQRT_H
        )
        validate.at_most("speed_scale_error", self.speed_scale_error, limits.SPEED_SCALE_ERROR)
        if self.speed_scale_error <= -1.0:
            raise ConfigError(
                f"speed_scale_error={self.speed_scale_error!r} must be > -1 (a fraction: 0.01 reads 1 % high)"
            )
        validate.in_range("heading_noise_deg", self.heading_noise_deg, 0.0, 180.0, "deg")
        validate.non_negative("speed_noise_mps", self.speed_noise_mps, "m/s", limits.SPEED_MPS)

    @property
    def bias_walk_rad_per_sqrt_s(self) -> float:
        """The random-walk intensity in rad/sqrt(s)."""
        return math.radians(self.bias_walk_deg_per_sqrt_h) / _SQRT_S_PER_SQRT_H

    @property
    def is_noisy(self) -> bool:
        """Whether any random error source is on."""
        return self.bias_walk_deg_per_sqrt_h > 0.0 or self.heading_noise_deg > 0.0 or self.speed_noise_mps > 0.0


def steady_error_rate_percent_dt(config: NavErrorConfig) -> float:
    """The DR error growth of the deterministic errors on a long straight leg, in % of distance.

    With bias ``b`` and scale error ``s`` the DR velocity is the true one times
    ``(1 + s) e^{i b}``, so the error grows at ``|(1 + s) e^{i b} - 1|`` of the
    distance travelled: ``100 * sqrt((1 + s)^2 - 2 (1 + s) cos b + 1)`` %DT
    (2.618 %DT for a 1.5 deg bias). Computed as a hypot, which stays accurate
    for tiny errors where the square-root form cancels.

    Args:
        config: The error sources; the random ones are ignored.

    Returns:
        The error rate in percent of distance travelled.
    """
    b = math.radians(config.compass_bias_deg)
    gain = 1.0 + config.speed_scale_error
    return 100.0 * math.hypot(gain * math.cos(b) - 1.0, gain * math.sin(b))


class DeadReckoner:
    """One vehicle's dead-reckoned position, integrated from erroneous heading and speed.

    ``north`` and ``east`` are plain attributes so a navigation correction can
    move the DR position. The position integrates the mean measured speed along
    the midpoint of consecutive measured headings over each step, the same rule
    :func:`sim.vehicle.step` moves the truth with, so an error-free reckoner
    started from the vehicle's heading and speed follows the vehicle (to rounding).

    Attributes:
        north: DR position north, metres.
        east: DR position east, metres.
        measured_heading: The latest measured heading, radians in ``[-pi, pi)``.
        measured_speed: The latest measured speed, m/s (>= 0).
    """

    __slots__ = (
        "_bias0",
        "_gain",
        "_heading_sigma",
        "_noisy",
        "_rng",
        "_row",
        "_rows",
        "_speed_sigma",
        "_walk",
        "_walk_sigma",
        "_warm",
        "config",
        "east",
        "measured_heading",
        "measured_speed",
        "north",
    )

    def __init__(
        self,
        config: NavErrorConfig,
        north0: float,
        east0: float,
        rng: np.random.Generator,
        *,
        heading0: float | None = None,
        speed0: float = 0.0,
    ) -> None:
        """Start dead-reckoning at ``(north0, east0)``.

        Args:
            config: The error sources.
            north0: Start position north, metres.
            east0: Start position east, metres.
            rng: The only source of random numbers.
            heading0: The true heading at the start, radians. If given, the
                first step integrates from a measurement of it (with ``speed0``);
                if not, the first step uses its own measurement alone.
            speed0: The true speed at the start, m/s (used with ``heading0``).

        Raises:
            ConfigError: If a start value is not finite or ``speed0`` is negative.
        """
        self.config = config
        self.north = validate.finite("north0", north0, "m")
        self.east = validate.finite("east0", east0, "m")
        self._rng = rng
        self._bias0 = math.radians(config.compass_bias_deg)
        self._gain = 1.0 + config.speed_scale_error
        self._walk_sigma = config.bias_walk_rad_per_sqrt_s
        self._heading_sigma = math.radians(config.heading_noise_deg)
        self._speed_sigma = config.speed_noise_mps
        self._noisy = config.is_noisy
        self._walk = 0.0
        self._rows: list[list[float]] = []
        self._row = _BLOCK_STEPS  # empty: the first noisy sample draws a block
        self.measured_heading = 0.0
        self.measured_speed = 0.0
        self._warm = heading0 is not None
        if heading0 is not None:
            self._measure(
                validate.finite("heading0", heading0, "rad"), validate.non_negative("speed0", speed0, "m/s"), 0.0
            )

    @property
    def bias(self) -> float:
        """The current compass bias (constant plus random walk), radians."""
        return self._bias0 + self._walk

    def _measure(self, true_heading: float, true_speed: float, dt: float) -> None:
        """Advance the bias walk by ``dt`` and take one heading and speed measurement."""
        heading = true_heading + self._bias0
        speed = true_speed * self._gain
        if self._noisy:
            if self._row == _BLOCK_STEPS:
                self._rows = self._rng.standard_normal((_BLOCK_STEPS, _NORMALS_PER_STEP)).tolist()
                self._row = 0
            z_walk, z_heading, z_speed = self._rows[self._row]
            self._row += 1
            self._walk += self._walk_sigma * math.sqrt(dt) * z_walk
            heading += self._walk + self._heading_sigma * z_heading
            speed += self._speed_sigma * z_speed
            speed = max(speed, 0.0)
        self.measured_heading = wrap_scalar(heading)
        self.measured_speed = speed

    def step(self, true_heading: float, true_speed: float, dt: float) -> None:
        """Measure the vehicle's heading and speed at the end of a step and integrate over it.

        Args:
            true_heading: The vehicle's true heading at the end of the step, radians.
            true_speed: Its true speed at the end of the step, m/s.
            dt: Step length in seconds, > 0 (not checked here: this is the hot loop).
        """
        h0 = self.measured_heading
        v0 = self.measured_speed
        self._measure(true_heading, true_speed, dt)
        h1 = self.measured_heading
        v1 = self.measured_speed
        if self._warm:
            mid = h0 + 0.5 * wrap_scalar(h1 - h0)
            distance = 0.5 * (v0 + v1) * dt
        else:
            # No earlier sample to average with: the first step uses its own.
            self._warm = True
            mid = h1
            distance = v1 * dt
        self.north += distance * math.cos(mid)
        self.east += distance * math.sin(mid)

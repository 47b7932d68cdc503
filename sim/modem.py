"""A modem's settings: its timing, its loss model and its dead zones, and the thesis's spurious ranges.

:class:`ModemConfig` is what a scenario's ``[modem]`` table holds;
:mod:`sim.acoustics` runs the channel these settings describe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopnav import limits, validate
from coopnav.comms import frame_format
from coopnav.errors import CodecError, ConfigError
from coopnav.frames import ArrayLike, FloatArray

#: Steepness of the range-dependent loss curve: with exponent 4 the loss rate
#: is under 7 % at half the 50 % range and over 99 % at twice it.
LOSS_EXPONENT = 4.0


def spurious_error(u_spurious: ArrayLike, u_size: ArrayLike, u_sign: ArrayLike, p: float, max_m: float) -> FloatArray:
    """The thesis's spurious range error (``calculateRanges``) from three uniforms per range.

    With probability ``p`` a range gets an error uniform in ``[0, max_m)`` with a
    random sign. The caller always draws the three uniforms, whatever the outcome,
    so the random stream does not depend on the geometry. Shared by the MATLAB
    study model and the acoustic channel.

    Args:
        u_spurious: Uniform in [0, 1): spurious when above ``1 - p``.
        u_size: Uniform in [0, 1): the error's size as a fraction of ``max_m``.
        u_sign: Uniform in [0, 1): positive when above 0.5.
        p: Probability of a spurious range.
        max_m: Largest error (m).

    Returns:
        The errors (m), the broadcast shape of the uniforms.
    """
    spurious = np.asarray(u_spurious) > 1.0 - p
    sign = np.where(np.asarray(u_sign) > 0.5, 1.0, -1.0)
    return np.asarray(np.where(spurious, sign * np.asarray(u_size) * max_m, 0.0), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class DeadZone:
    """A window in which nothing gets through (the workbench's "force dead zone").

    Give either ``start_s``, or ``after_leg`` and ``vehicle`` to open it when that
    vehicle completes that leg of its mission (legs count from 1).

    Attributes:
        duration_s: Length of the window.
        start_s: Fixed start time.
        after_leg: Open when ``vehicle`` completes this leg.
        vehicle: The vehicle whose leg opens the window.
    """

    duration_s: float = 60.0
    start_s: float | None = None
    after_leg: int | None = None
    vehicle: str = ""

    def __post_init__(self) -> None:
        validate.positive("duration_s", self.duration_s, "s")
        if (self.start_s is None) == (self.after_leg is None):
            raise ConfigError("a dead zone needs exactly one of start_s or after_leg (with vehicle)")
        if self.start_s is not None:
            validate.non_negative("start_s", self.start_s, "s")
        if self.after_leg is not None:
            validate.int_at_least("after_leg", self.after_leg, 1)
            if not self.vehicle:
                raise ConfigError("a dead zone with after_leg needs the vehicle whose leg opens it")


@dataclass(frozen=True, slots=True)
class ModemConfig:
    """The acoustic channel's parameters.

    Attributes:
        sound_speed_mps: Speed of sound.
        packet_duration_s: Air time of one data packet (status request or report).
        ping_duration_s: Air time of a ranging ping and of its reply.
        turnaround_s: Fixed, calibrated transponder delay of a ranging reply.
        ranging_cycle_s: Shortest time a ranging cycle holds the channel.
        range_sigma_m: One-sigma TWTT range noise.
        p_spurious: Probability that a range is spurious (the thesis's model).
        max_spurious_m: Largest spurious error (uniform, random sign).
        loss_probability: Fixed packet loss rate.
        loss_half_range_m: Range at which the range-dependent loss reaches 50 %
            (0 disables it).
        max_range_m: Beyond this range nothing is heard.
        queue_length: Packets a vehicle's modem holds while the channel is busy.
        dead_zones: Windows in which nothing gets through.
        frame: The frame format status reports and requests travel in (``float64``, ``mini96``,
            ``micromodem32``: :mod:`coopnav.comms.formats`); a packed format's rounding reaches
            the receiver, and every frame's bytes are counted.
    """

    sound_speed_mps: float = 1500.0
    packet_duration_s: float = 2.0
    ping_duration_s: float = 0.2
    turnaround_s: float = 0.5
    ranging_cycle_s: float = 3.0
    range_sigma_m: float = 1.0
    p_spurious: float = 0.0
    max_spurious_m: float = 0.0
    loss_probability: float = 0.0
    loss_half_range_m: float = 0.0
    max_range_m: float = 3000.0
    queue_length: int = 4
    dead_zones: tuple[DeadZone, ...] = ()
    frame: str = "float64"

    def __post_init__(self) -> None:
        try:
            frame_format(self.frame)
        except CodecError as e:
            raise ConfigError(f"modem.frame: {e}") from None
        validate.positive("sound_speed_mps", self.sound_speed_mps, "m/s")
        for name in ("packet_duration_s", "ping_duration_s", "turnaround_s", "ranging_cycle_s"):
            validate.non_negative(name, getattr(self, name), "s", limits.DURATION_S)
        validate.positive("range_sigma_m", self.range_sigma_m, "m", limits.DISTANCE_M)
        validate.in_range("p_spurious", self.p_spurious, 0.0, 1.0)
        validate.non_negative("max_spurious_m", self.max_spurious_m, "m", limits.DISTANCE_M)
        validate.in_range("loss_probability", self.loss_probability, 0.0, 1.0)
        validate.non_negative("loss_half_range_m", self.loss_half_range_m, "m", limits.DISTANCE_M)
        validate.positive("max_range_m", self.max_range_m, "m", limits.DISTANCE_M)
        validate.int_at_least("queue_length", self.queue_length, 1)

    def loss_rate(self, range_m: float) -> float:
        """Probability that a packet over ``range_m`` is lost (outside dead zones).

        Args:
            range_m: Distance between sender and receiver.

        Returns:
            The loss probability.
        """
        if range_m > self.max_range_m:
            return 1.0
        p_range = (
            0.0 if self.loss_half_range_m == 0.0 else 1.0 - 0.5 ** ((range_m / self.loss_half_range_m) ** LOSS_EXPONENT)
        )
        return 1.0 - (1.0 - self.loss_probability) * (1.0 - p_range)

"""The acoustic modem channel: one shared, half-duplex channel between all vehicles.

A packet occupies the channel from the start of its transmission until it has
arrived (its duration plus the propagation time at the speed of sound); a
two-way-travel-time (TWTT) ranging cycle occupies it from the ping until the
transponded reply is back, and never less than the modem's ranging cycle.
Nothing else is sent meanwhile: what vehicles ask to send waits in a short
FIFO. A packet can be lost: a fixed rate, a rate that grows with range, beyond
the maximum range always, and always inside a dead zone (a scheduled window, or
one that opens when a vehicle completes a given mission leg). All randomness
comes from the generator the channel is given.

Defaults are close to a WHOI Micro-Modem: data packets of about 2 s (1-3 s for
the FSK and PSK rates), a ranging cycle of 3 s, and TWTT ranges good to about
a metre (timing of ~1 ms at 1500 m/s).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from collections import Counter, deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import ArrayLike, FloatArray
from coopnav.messages import CommsEvent, RangeMeasurement, StatusReport, StatusRequest

Packet = Literal["status_request", "status", "range"]
Delivery = StatusRequest | StatusReport | RangeMeasurement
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

    def __post_init__(self) -> None:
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


class Kinematics(NamedTuple):
    """A vehicle's true position and velocity, which the channel needs for propagation."""

    north: float
    east: float
    depth: float
    v_north: float
    v_east: float


@dataclass(slots=True)
class _Outgoing:
    packet: Packet
    src: str
    dst: str
    t_queued: float
    report: StatusReport | None = None


class AcousticChannel:
    """The shared channel. The engine feeds it true kinematics; vehicles queue packets."""

    def __init__(self, config: ModemConfig, rng: np.random.Generator) -> None:
        """Create an idle channel.

        Args:
            config: The channel's parameters.
            rng: The simulation's one generator.
        """
        self.config = config
        self._rng = rng
        self._queue: deque[_Outgoing] = deque()
        self._events: list[tuple[float, int, str, _Outgoing, float]] = []
        self._seq = 0
        self._busy_until = -math.inf
        self._now = 0.0
        self._kin: Mapping[str, Kinematics] = {}
        self._zones: list[tuple[float, float]] = [
            (z.start_s, z.start_s + z.duration_s) for z in config.dead_zones if z.start_s is not None
        ]
        self.counts: Counter[str] = Counter()
        self.events: list[CommsEvent] = []
        self.deliveries: list[tuple[str, Delivery]] = []
        self._range_times: dict[int, float] = {}

    # --- what a vehicle's modem driver offers -------------------------------------------
    def send(self, packet: Packet, src: str, dst: str, t: float, report: StatusReport | None = None) -> bool:
        """Queue a packet (a status request, a status report, or a ranging cycle).

        Args:
            packet: What to send.
            src: Sending vehicle.
            dst: Addressed vehicle.
            t: Time of the request.
            report: The status report, for ``packet="status"``.

        Returns:
            False if the sender's queue was full and the packet was dropped.
        """
        if packet == "status" and report is None:
            raise ValueError("a status packet needs its report")
        if sum(o.src == src for o in self._queue) >= self.config.queue_length:
            self._event(t, "dropped_queue_full", packet, src, dst)
            return False
        self._queue.append(_Outgoing(packet, src, dst, t, report))
        if t < self._busy_until:
            self._event(t, "queued", packet, src, dst)
        return True

    # --- the engine's side ---------------------------------------------------------------
    def note_leg_completed(self, vehicle: str, leg: int, t: float) -> None:
        """Open any dead zone that waits for ``vehicle`` to complete ``leg``.

        Args:
            vehicle: The vehicle.
            leg: The leg just completed (from 1).
            t: Time of completion.
        """
        for z in self.config.dead_zones:
            if z.after_leg == leg and z.vehicle == vehicle:
                self._zones.append((t, t + z.duration_s))
                self._event(t, "dead_zone_opened", "status", vehicle, vehicle, f"{z.duration_s:g} s")

    def in_dead_zone(self, t: float) -> bool:
        """Whether ``t`` falls in a dead zone."""
        return any(a <= t < b for a, b in self._zones)

    def state(self, t: float) -> str:
        """``"dead_zone"``, ``"busy"`` or ``"idle"`` at time ``t`` (for reports)."""
        if self.in_dead_zone(t):
            return "dead_zone"
        return "busy" if t < self._busy_until else "idle"

    def advance(self, t: float, kinematics: Mapping[str, Kinematics]) -> list[tuple[str, Delivery]]:
        """Process everything due by ``t``.

        Args:
            t: The new time.
            kinematics: True kinematics of every vehicle at ``t``.

        Returns:
            ``(recipient, message)`` pairs delivered since the last call.
        """
        self._now, self._kin = t, kinematics
        self.deliveries = []
        while True:
            if self._queue and self._busy_until <= t and (not self._events or self._events[0][0] > self._busy_until):
                t_queued = self._queue[0].t_queued
                self._start(self._queue.popleft(), max(self._busy_until, t_queued))
                continue
            if self._events and self._events[0][0] <= t:
                when, _, kind, out, value = heapq.heappop(self._events)
                self._handle(when, kind, out, value)
                continue
            break
        return self.deliveries

    # --- internals -------------------------------------------------------------------------
    def _range_at(self, a: str, b: str, t: float) -> float:
        ka, kb = self._kin[a], self._kin[b]
        dt = t - self._now  # event times fall inside the step that ends now: extrapolate back
        dn = (ka.north - kb.north) + (ka.v_north - kb.v_north) * dt
        de = (ka.east - kb.east) + (ka.v_east - kb.v_east) * dt
        return math.sqrt(dn * dn + de * de + (ka.depth - kb.depth) ** 2)

    def _schedule(self, when: float, kind: str, out: _Outgoing, value: float = 0.0) -> None:
        self._seq += 1
        heapq.heappush(self._events, (when, self._seq, kind, out, value))

    def _event(self, t: float, kind: str, packet: str, src: str, dst: str, detail: str = "") -> None:
        self.counts[f"{packet}:{kind}"] += 1
        self.events.append(CommsEvent(t, kind, packet, src, dst, detail))

    def _start(self, out: _Outgoing, t0: float) -> None:
        cfg = self.config
        r0 = self._range_at(out.src, out.dst, t0)
        self._event(t0, "sent", out.packet, out.src, out.dst, f"range {r0:.1f} m")
        if out.packet == "range":
            arrive = t0 + cfg.ping_duration_s + r0 / cfg.sound_speed_mps
            self._schedule(arrive, "ping_arrived", out, t0)
            # The reply leaves after the turnaround; its travel time is known only then.
            self._busy_until = max(
                t0 + cfg.ranging_cycle_s, arrive + cfg.turnaround_s + cfg.ping_duration_s + r0 / cfg.sound_speed_mps
            )
        else:
            arrive = t0 + cfg.packet_duration_s + r0 / cfg.sound_speed_mps
            self._schedule(arrive, "arrived", out, t0)
            self._busy_until = arrive

    def _lost(self, t_sent: float, t_arrive: float, range_m: float) -> str | None:
        if self.in_dead_zone(t_sent) or self.in_dead_zone(t_arrive):
            return "lost_dead_zone"
        # One uniform per leg whatever the outcome, so the stream does not depend on geometry.
        return "lost" if self._rng.random() < self.config.loss_rate(range_m) else None

    def _handle(self, when: float, kind: str, out: _Outgoing, value: float) -> None:
        cfg = self.config
        if kind == "arrived":
            r = self._range_at(out.src, out.dst, when)
            lost = self._lost(value, when, r)
            if lost:
                self._event(when, lost, out.packet, out.src, out.dst)
                return
            self._event(when, "delivered", out.packet, out.src, out.dst)
            if out.packet == "status_request":
                self.deliveries.append((out.dst, StatusRequest(value, when, out.src, out.dst)))
            else:
                assert out.report is not None
                self.deliveries.append((out.dst, dataclasses.replace(out.report, t_received=when)))
        elif kind == "ping_arrived":
            r_out = self._range_at(out.src, out.dst, when)
            lost = self._lost(value, when, r_out)
            if lost:
                self._event(when, lost, "range", out.src, out.dst, "ping")
                return
            t_reply = when + cfg.turnaround_s
            r_back = self._range_at(out.src, out.dst, t_reply)
            back = t_reply + cfg.ping_duration_s + r_back / cfg.sound_speed_mps
            self._busy_until = max(self._busy_until, back)
            self._schedule(back, "reply_arrived", out, (r_out + r_back) / 2.0)
            self._schedule_range_time(out, when + cfg.turnaround_s / 2.0)
        elif kind == "reply_arrived":
            lost = self._lost(when - cfg.ping_duration_s, when, value)
            if lost:
                self._event(when, lost, "range", out.src, out.dst, "reply")
                return
            t_mid = self._range_times.pop(id(out))
            measured = value + cfg.range_sigma_m * float(self._rng.standard_normal()) + self._spurious()
            self._event(when, "delivered", "range", out.src, out.dst, f"{measured:.2f} m")
            self.deliveries.append(
                (out.src, RangeMeasurement(t_mid, out.src, out.dst, max(measured, 0.0), cfg.range_sigma_m))
            )

    def _schedule_range_time(self, out: _Outgoing, t_mid: float) -> None:
        # The time a TWTT range applies to: the transponder's, halfway through its turnaround.
        self._range_times[id(out)] = t_mid

    def _spurious(self) -> float:
        u = self._rng.random(3)
        return float(spurious_error(u[0], u[1], u[2], self.config.p_spurious, self.config.max_spurious_m))

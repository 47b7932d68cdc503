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

import heapq
import math
from collections import Counter, deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from coopnav.comms import Addresses, decode, encode_report, encode_request, frame_format
from coopnav.messages import CommsEvent, RangeMeasurement, StatusReport, StatusRequest
from sim.modem import ModemConfig, spurious_error

Packet = Literal["status_request", "status", "range"]
Delivery = StatusRequest | StatusReport | RangeMeasurement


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
    frame: bytes = b""


class AcousticChannel:
    """The shared channel. The engine feeds it true kinematics; vehicles queue packets."""

    def __init__(self, config: ModemConfig, rng: np.random.Generator, vehicles: Sequence[str] = ()) -> None:
        """Create an idle channel.

        Args:
            config: The channel's parameters.
            rng: The simulation's one generator.
            vehicles: The fleet, in modem-address order (default: each sender and receiver is
                given the next address as it first uses the channel).
        """
        self.config = config
        self._format = frame_format(config.frame)
        self._addresses = Addresses(tuple(dict.fromkeys(vehicles)))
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
        #: Bytes put on the air by packet kind (every frame sent, lost or not; ranging pings carry none).
        self.bytes_sent: Counter[str] = Counter()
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
            out.frame = self._encode(out, t0)
            self.bytes_sent[out.packet] += len(out.frame)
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
            self.deliveries.append((out.dst, decode(out.frame, self._format, self._addresses, when)))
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

    def _fleet(self, *names: str) -> Addresses:
        """The address table, a vehicle new to the channel given the next address (rebuilt only then)."""
        new = [n for n in dict.fromkeys(names) if n not in self._addresses.vehicles]
        if new:
            self._addresses = Addresses((*self._addresses.vehicles, *new))
        return self._addresses

    def _encode(self, out: _Outgoing, t0: float) -> bytes:
        """The frame the sender's modem puts on the air (a packed format's rounding included)."""
        fleet = self._fleet(out.src, out.dst)
        if out.packet == "status_request":
            return encode_request(StatusRequest(t0, t0, out.src, out.dst), self._format, fleet)
        assert out.report is not None
        return encode_report(out.report, self._format, fleet)

    def _schedule_range_time(self, out: _Outgoing, t_mid: float) -> None:
        # The time a TWTT range applies to: the transponder's, halfway through its turnaround.
        self._range_times[id(out)] = t_mid

    def _spurious(self) -> float:
        u = self._rng.random(3)
        return float(spurious_error(u[0], u[1], u[2], self.config.p_spurious, self.config.max_spurious_m))

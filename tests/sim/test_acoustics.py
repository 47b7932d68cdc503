"""sim.acoustics: the shared, half-duplex acoustic channel, driven directly."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np
import pytest
from tolerances import fraction_tolerance, monte_carlo_tolerance, std_tolerance

from coopnav.comms import frame_format
from coopnav.errors import ConfigError
from coopnav.messages import CommsEvent, RangeMeasurement, StatusReport, StatusRequest
from sim.acoustics import AcousticChannel, Delivery, Kinematics, Packet
from sim.modem import LOSS_EXPONENT, DeadZone, ModemConfig

DT = 0.1
C = 1500.0
DIST = 300.0
#: Two parked vehicles 300 m apart at the same depth (fv at the origin, lv due north).
KIN: dict[str, Kinematics] = {
    "fv": Kinematics(0.0, 0.0, 5.0, 0.0, 0.0),
    "lv": Kinematics(DIST, 0.0, 5.0, 0.0, 0.0),
}

Send = tuple[Packet, str, str, StatusReport | None]


def channel(seed: int = 1, **overrides: object) -> AcousticChannel:
    """A channel with near-noiseless ranges unless ``overrides`` say otherwise."""
    kwargs: dict[str, object] = {"range_sigma_m": 1e-6, **overrides}
    return AcousticChannel(ModemConfig(**kwargs), np.random.default_rng(seed))  # type: ignore[arg-type]


def step_through(
    ch: AcousticChannel,
    t_end: float,
    sends: Mapping[int, Sequence[Send]] | None = None,
    kin: Mapping[str, Kinematics] = KIN,
    k_start: int = 0,
) -> list[tuple[float, str, Delivery]]:
    """Advance ``ch`` every 0.1 s from step ``k_start`` to ``t_end``.

    ``sends[k]`` are queued at step ``k`` (time ``k * 0.1``) just before that step's
    ``advance``. Returns ``(time of the advance call, recipient, message)`` triples.
    """
    out: list[tuple[float, str, Delivery]] = []
    for k in range(k_start, round(t_end / DT) + 1):
        t = k * DT
        for packet, src, dst, report in (sends or {}).get(k, ()):
            ch.send(packet, src, dst, t, report)
        out += [(t, who, msg) for who, msg in ch.advance(t, kin)]
    return out


def report(t_sent: float = 1.0) -> StatusReport:
    return StatusReport(
        t_sent=t_sent,
        t_received=t_sent,
        vehicle="lv",
        north=123.25,
        east=-45.5,
        depth=5.0,
        course=0.75,
        speed=1.5,
        current_wp=(200.0, -40.0),
        next_wp=None,
    )


def kinds(events: Sequence[CommsEvent], packet: str | None = None) -> list[str]:
    return [e.kind for e in events if packet is None or e.packet == packet]


def sent_times(events: Sequence[CommsEvent], packet: str | None = None) -> list[float]:
    return [e.t for e in events if e.kind == "sent" and (packet is None or e.packet == packet)]


def ranging_cycles(cfg: ModemConfig, seed: int, n: int, kin: Mapping[str, Kinematics] = KIN) -> list[RangeMeasurement]:
    """``n`` ranging cycles fv -> lv, one every 4 s, two ``advance`` calls per cycle."""
    ch = AcousticChannel(cfg, np.random.default_rng(seed))
    out: list[RangeMeasurement] = []
    for k in range(n):
        t = 4.0 * k
        assert ch.send("range", "fv", "lv", t)
        assert ch.advance(t, kin) == []
        for who, msg in ch.advance(t + 3.5, kin):
            assert who == "fv"
            assert isinstance(msg, RangeMeasurement)
            out.append(msg)
    return out


# --- status requests and reports --------------------------------------------------------------


@pytest.mark.parametrize("distance", [300.0, 1200.0, 2900.0])
def test_status_request_arrives_after_packet_duration_plus_travel_time(distance: float) -> None:
    # lv on a 3-4-5 bearing so that both coordinates matter
    kin = {"fv": KIN["fv"], "lv": Kinematics(0.6 * distance, 0.8 * distance, 5.0, 0.0, 0.0)}
    ch = channel()
    got = step_through(ch, 6.0, {10: [("status_request", "fv", "lv", None)]}, kin)
    assert len(got) == 1
    t_call, who, msg = got[0]
    assert who == "lv"
    assert isinstance(msg, StatusRequest)
    assert (msg.src, msg.dst) == ("fv", "lv")
    assert msg.t_sent == pytest.approx(1.0, abs=1e-9)
    expected = 1.0 + 2.0 + distance / C
    assert msg.t_received == pytest.approx(expected, abs=1e-6)
    # handed over at the first 0.1 s step at or after the (exact) arrival time
    assert expected - 1e-9 <= t_call < expected + DT + 1e-9
    assert ch.counts == {"status_request:sent": 1, "status_request:delivered": 1}
    assert [(e.kind, e.packet, e.src, e.dst) for e in ch.events] == [
        ("sent", "status_request", "fv", "lv"),
        ("delivered", "status_request", "fv", "lv"),
    ]
    assert ch.events[0].t == pytest.approx(1.0, abs=1e-9)
    assert ch.events[1].t == pytest.approx(expected, abs=1e-6)
    assert ch.events[0].detail == f"range {distance:.1f} m"


def test_status_report_arrives_with_t_received_set_and_content_unchanged() -> None:
    ch = channel()
    sent = report(t_sent=0.5)
    got = step_through(ch, 6.0, {10: [("status", "lv", "fv", sent)]})
    assert len(got) == 1
    _, who, msg = got[0]
    assert who == "fv"
    assert isinstance(msg, StatusReport)
    assert msg.t_received == pytest.approx(1.0 + 2.0 + DIST / C, abs=1e-6)
    assert msg.t_sent == 0.5  # the LV's own clock stamp is left alone
    for name in ("vehicle", "north", "east", "depth", "course", "speed", "current_wp", "next_wp"):
        assert getattr(msg, name) == getattr(sent, name), name
    assert ch.counts == {"status:sent": 1, "status:delivered": 1}


@pytest.mark.parametrize("frame", ["micromodem32", "mini96"])
def test_a_packed_frame_delivers_the_report_rounded_and_counts_its_bytes(frame: str) -> None:
    fmt = frame_format(frame)
    ch = channel(frame=frame)
    sent = dataclasses.replace(report(t_sent=0.5), north=123.2567, speed=1.2345)
    got = step_through(ch, 6.0, {10: [("status", "lv", "fv", sent)], 30: [("status_request", "fv", "lv", None)]})
    msg = got[0][2]
    assert isinstance(msg, StatusReport)
    assert msg.north != sent.north
    assert abs(msg.north - sent.north) <= fmt.north.quantum / 2.0
    assert abs(msg.speed - sent.speed) <= fmt.speed.quantum / 2.0
    assert ch.bytes_sent == {"status": fmt.frame_bytes, "status_request": fmt.frame_bytes}


def test_the_default_float64_frame_counts_its_bytes() -> None:
    ch = channel()
    step_through(ch, 6.0, {10: [("status", "lv", "fv", report(t_sent=0.5))]})
    waypoints = len(report().plan)
    assert ch.bytes_sent == {"status": 2 + 8 * (6 + 2 * waypoints)}  # header, six doubles, the waypoints'


def test_an_unknown_frame_format_is_one_line() -> None:
    with pytest.raises(ConfigError, match=r"^modem\.frame: frame format 'wifi' is unknown; use one of micromodem32"):
        ModemConfig(frame="wifi")


def test_status_packet_needs_its_report() -> None:
    ch = channel()
    with pytest.raises(ValueError, match="needs its report"):
        ch.send("status", "lv", "fv", 0.0)


def test_longer_packet_duration_delays_the_arrival() -> None:
    ch = channel(packet_duration_s=3.0, sound_speed_mps=1000.0)
    got = step_through(ch, 6.0, {0: [("status_request", "fv", "lv", None)]})
    assert len(got) == 1
    msg = got[0][2]
    assert isinstance(msg, StatusRequest)
    assert msg.t_received == pytest.approx(3.0 + DIST / 1000.0, abs=1e-9)


# --- ranging ----------------------------------------------------------------------------------


def test_twtt_range_is_the_true_distance_at_the_transponder_time() -> None:
    ch = channel()
    t0 = 1.0
    got: list[tuple[float, str, Delivery]] = []
    states: list[tuple[float, str]] = []
    for k in range(0, 80):
        t = k * DT
        if k == 10:
            assert ch.send("range", "fv", "lv", t)
        got += [(t, who, msg) for who, msg in ch.advance(t, KIN)]
        states.append((t, ch.state(t)))
    assert len(got) == 1
    t_call, who, msg = got[0]
    assert who == "fv"
    assert isinstance(msg, RangeMeasurement)
    assert (msg.src, msg.dst) == ("fv", "lv")
    assert msg.range_m == pytest.approx(DIST, abs=1e-5)
    assert msg.sigma_m == 1e-6
    # ping 0.2 s + 0.2 s out, the transponder's time is halfway through its 0.5 s turnaround
    assert msg.t == pytest.approx(t0 + 0.2 + DIST / C + 0.5 / 2.0, abs=1e-9)
    reply_back = t0 + 0.2 + DIST / C + 0.5 + 0.2 + DIST / C
    assert reply_back - 1e-9 <= t_call < reply_back + DT + 1e-9
    # the ranging cycle holds the channel for ranging_cycle_s = 3 s, however short the round trip
    busy = [t for t, s in states if s == "busy"]
    assert busy[0] == pytest.approx(t0)
    assert busy[-1] == pytest.approx(t0 + 3.0 - DT)
    assert all(s == "idle" for t, s in states if t < t0 - 1e-9 or t > t0 + 3.0 - 1e-9)
    assert ch.counts == {"range:sent": 1, "range:delivered": 1}
    assert ch.events[-1].detail == f"{msg.range_m:.2f} m"


def test_long_range_cycle_holds_the_channel_until_the_reply_is_back() -> None:
    dist = 1500.0
    kin = {"fv": KIN["fv"], "lv": Kinematics(0.0, dist, 5.0, 0.0, 0.0)}
    ch = channel(ranging_cycle_s=1.0)
    step_through(ch, 1.0, {10: [("range", "fv", "lv", None)]}, kin)
    # 0.2 + 1.0 out, 0.5 turnaround, 0.2 + 1.0 back = 2.9 s > ranging_cycle_s
    end = 1.0 + 0.2 + 1.0 + 0.5 + 0.2 + 1.0
    for t in (1.0, 2.0, 3.0, end - 0.01):
        assert ch.state(t) == "busy", t
    got = step_through(ch, 6.0, kin=kin, k_start=11)
    assert ch.state(end - 0.01) == "busy"
    assert ch.state(end + 0.01) == "idle"
    assert len(got) == 1
    msg = got[0][2]
    assert isinstance(msg, RangeMeasurement)
    assert msg.range_m == pytest.approx(dist, abs=1e-5)
    assert msg.t == pytest.approx(1.0 + 0.2 + 1.0 + 0.25, abs=1e-9)


def test_range_to_a_moving_vehicle_is_the_distance_at_the_measurement_time() -> None:
    # lv runs away due north at 1.5 m/s; every step the engine passes the true kinematics.
    ch = channel()
    got: list[RangeMeasurement] = []
    for k in range(0, 60):
        t = k * DT
        kin = {"fv": KIN["fv"], "lv": Kinematics(DIST + 1.5 * t, 0.0, 5.0, 1.5, 0.0)}
        if k == 10:
            ch.send("range", "fv", "lv", t)
        got += [m for _, m in ch.advance(t, kin) if isinstance(m, RangeMeasurement)]
    assert len(got) == 1
    msg = got[0]
    assert msg.range_m == pytest.approx(DIST + 1.5 * msg.t, abs=1e-5)
    # the ping leaves at 1.0 over the range at 1.0 (301.5 m)
    assert msg.t == pytest.approx(1.0 + 0.2 + (DIST + 1.5) / C + 0.25, abs=1e-9)


def test_range_noise_has_zero_mean_and_the_configured_sigma() -> None:
    sigma = 1.0
    ranges = ranging_cycles(ModemConfig(range_sigma_m=sigma), seed=7, n=4000)
    assert len(ranges) == 4000
    err = np.array([m.range_m for m in ranges]) - DIST
    # Monte Carlo bounds at Z_MONTE_CARLO standard errors (``tolerances``): the mean's is sigma / sqrt(n),
    # a normal sample's standard deviation's sigma / sqrt(2 (n - 1)): 0.079 and 0.056 m here.
    assert abs(float(err.mean())) < monte_carlo_tolerance(sigma, len(err))
    assert float(err.std(ddof=1)) == pytest.approx(sigma, abs=std_tolerance(sigma, len(err)))
    assert float(np.max(np.abs(err))) < 6.0 * sigma  # no spurious ranges when p_spurious = 0
    assert all(m.sigma_m == sigma for m in ranges)


def test_spurious_ranges_follow_the_thesis_model() -> None:
    sigma, p, max_spurious, n = 1.0, 0.4, 20.0, 4000
    cfg = ModemConfig(range_sigma_m=sigma, p_spurious=p, max_spurious_m=max_spurious)
    err = np.array([m.range_m for m in ranging_cycles(cfg, seed=3, n=n)]) - DIST
    assert len(err) == n
    # A spurious error is u * max with u ~ U(0, 1) and a random sign, plus the normal noise:
    # |error| > 5 sigma happens for a fraction p * (1 - 5 sigma / max) of the ranges (the normal
    # noise alone exceeds 5 sigma with probability 6e-7).
    big = np.abs(err) > 5.0 * sigma
    expected = p * (1.0 - 5.0 * sigma / max_spurious)  # 0.3
    # Each fraction of Bernoulli draws within Z_MONTE_CARLO standard errors, sqrt(q (1 - q) / n).
    assert float(big.mean()) == pytest.approx(expected, abs=fraction_tolerance(expected, n))
    # ... and the error magnitude is uniform: over 15 m for p * (1 - 15/20) = 10 %
    assert float(np.mean(np.abs(err) > 15.0)) == pytest.approx(p * 0.25, abs=fraction_tolerance(p * 0.25, n))
    # both signs equally likely
    assert float(np.mean(err[big] > 0)) == pytest.approx(0.5, abs=fraction_tolerance(0.5, int(big.sum())))
    # never beyond the largest spurious error plus the noise
    assert float(np.max(np.abs(err))) <= max_spurious + 6.0 * sigma
    assert float(np.max(np.abs(err))) > 0.9 * max_spurious


def test_ranges_are_never_negative() -> None:
    # 1 m apart with 20 m spurious errors: the measurement is clipped at 0
    kin = {"fv": KIN["fv"], "lv": Kinematics(1.0, 0.0, 5.0, 0.0, 0.0)}
    cfg = ModemConfig(range_sigma_m=0.5, p_spurious=0.5, max_spurious_m=20.0)
    ranges = [m.range_m for m in ranging_cycles(cfg, seed=5, n=400, kin=kin)]
    assert min(ranges) == 0.0
    assert sum(r == 0.0 for r in ranges) > 50


# --- loss -------------------------------------------------------------------------------------


def test_fixed_loss_probability_loses_that_fraction_of_packets() -> None:
    n = 3000
    ch = channel(loss_probability=0.3)
    delivered = 0
    for k in range(n):
        t = 2.5 * k
        ch.send("status_request", "fv", "lv", t)
        assert ch.advance(t, KIN) == []
        delivered += len(ch.advance(t + 2.4, KIN))
    lost = ch.counts["status_request:lost"]
    assert ch.counts["status_request:sent"] == n
    assert lost + delivered == n
    assert ch.counts["status_request:delivered"] == delivered
    assert kinds(ch.events).count("lost") == lost
    assert lost / n == pytest.approx(0.3, abs=fraction_tolerance(0.3, n))


def test_ranging_cycle_needs_both_legs_through() -> None:
    n = 2000
    cfg = ModemConfig(range_sigma_m=1e-6, loss_probability=0.3)
    ch = AcousticChannel(cfg, np.random.default_rng(11))
    for k in range(n):
        t = 4.0 * k
        ch.send("range", "fv", "lv", t)
        ch.advance(t, KIN)
        ch.advance(t + 3.5, KIN)
    delivered = ch.counts["range:delivered"]
    lost_ping = sum(e.kind == "lost" and e.detail == "ping" for e in ch.events)
    lost_reply = sum(e.kind == "lost" and e.detail == "reply" for e in ch.events)
    assert delivered + lost_ping + lost_reply == n
    assert lost_ping / n == pytest.approx(0.3, abs=fraction_tolerance(0.3, n))
    assert lost_reply / (n - lost_ping) == pytest.approx(0.3, abs=fraction_tolerance(0.3, n - lost_ping))
    assert delivered / n == pytest.approx(0.49, abs=fraction_tolerance(0.49, n))


def test_everything_beyond_max_range_is_lost() -> None:
    kin = {"fv": KIN["fv"], "lv": Kinematics(3000.0, 1000.0, 5.0, 0.0, 0.0)}  # 3162 m
    ch = channel(max_range_m=3000.0)
    sends: dict[int, list[Send]] = {
        100 * j: [("status_request", "fv", "lv", None), ("status", "lv", "fv", report())] for j in range(20)
    }
    sends[2050] = [("range", "fv", "lv", None)]
    got = step_through(ch, 220.0, sends, kin)
    assert got == []
    assert ch.counts["status_request:sent"] == 20
    assert ch.counts["status_request:lost"] == 20
    assert ch.counts["status:lost"] == 20
    assert ch.counts["range:lost"] == 1
    assert "delivered" not in kinds(ch.events)


def test_loss_rate_is_half_at_the_half_range_and_monotone() -> None:
    cfg = ModemConfig(loss_half_range_m=1000.0, max_range_m=3000.0)
    assert cfg.loss_rate(0.0) == 0.0
    assert cfg.loss_rate(1000.0) == pytest.approx(0.5, abs=1e-12)
    # the documented steepness: under 7 % at half the 50 % range, over 99 % at twice it
    assert cfg.loss_rate(500.0) == pytest.approx(1.0 - 0.5 ** (0.5**LOSS_EXPONENT), abs=1e-12)
    assert cfg.loss_rate(500.0) < 0.07
    assert cfg.loss_rate(2000.0) > 0.99
    assert cfg.loss_rate(3000.5) == 1.0
    rates = [cfg.loss_rate(float(r)) for r in np.linspace(0.0, 3500.0, 701)]
    assert all(b >= a for a, b in itertools.pairwise(rates))
    assert all(0.0 <= r <= 1.0 for r in rates)
    # combined with a fixed rate: 1 - (1 - 0.2)(1 - 0.5)
    both = ModemConfig(loss_half_range_m=1000.0, loss_probability=0.2)
    assert both.loss_rate(1000.0) == pytest.approx(0.6, abs=1e-12)
    # without a half range the fixed rate applies at every range up to the maximum
    flat = ModemConfig(loss_probability=0.25, max_range_m=2000.0)
    assert {flat.loss_rate(r) for r in (0.0, 100.0, 1999.0, 2000.0)} == {0.25}
    assert flat.loss_rate(2000.01) == 1.0


def test_range_dependent_loss_loses_half_the_packets_at_the_half_range() -> None:
    n = 2000
    ch = channel(loss_half_range_m=DIST)
    for k in range(n):
        t = 2.5 * k
        ch.send("status_request", "fv", "lv", t)
        ch.advance(t, KIN)
        ch.advance(t + 2.4, KIN)
    assert ch.counts["status_request:lost"] / n == pytest.approx(0.5, abs=fraction_tolerance(0.5, n))


# --- dead zones -------------------------------------------------------------------------------


def test_scheduled_dead_zone_loses_every_packet_sent_or_arriving_inside_it() -> None:
    ch = channel(dead_zones=(DeadZone(start_s=10.0, duration_s=60.0),))
    # a status request every 3 s from 0 to 99 s; each is 2.2 s on the channel
    got = step_through(ch, 105.0, {30 * j: [("status_request", "fv", "lv", None)] for j in range(34)})
    assert kinds(ch.events).count("sent") == 34
    pairs = list(zip(ch.events[0::2], ch.events[1::2], strict=True))
    assert all(s.kind == "sent" for s, _ in pairs)
    lost_at: list[float] = []
    delivered_at: list[float] = []
    for s, outcome in pairs:
        inside = 10.0 <= s.t < 70.0 or 10.0 <= s.t + 2.2 < 70.0
        assert outcome.kind == ("lost_dead_zone" if inside else "delivered"), s.t
        (lost_at if inside else delivered_at).append(round(s.t, 6))
    assert lost_at == [9.0 + 3.0 * j for j in range(21)]  # 9 s (arriving at 11.2) ... 69 s
    assert delivered_at[:3] == [0.0, 3.0, 6.0]
    assert delivered_at[3] == 72.0
    assert all(not (7.8 <= msg.t_sent < 70.0) for _, _, msg in got if isinstance(msg, StatusRequest))
    assert len(got) == len(delivered_at) == 13
    assert ch.counts["status_request:lost_dead_zone"] == 21
    assert "lost" not in kinds(ch.events)


def test_scheduled_dead_zone_state_and_ranging() -> None:
    ch = channel(dead_zones=(DeadZone(start_s=10.0, duration_s=60.0),))
    assert ch.state(9.99) == "idle"
    assert ch.state(10.0) == "dead_zone"
    assert ch.state(69.99) == "dead_zone"
    assert ch.state(70.0) == "idle"
    assert ch.in_dead_zone(40.0)
    assert not ch.in_dead_zone(70.0)
    got = step_through(ch, 90.0, {200: [("range", "fv", "lv", None)], 800: [("range", "fv", "lv", None)]})
    assert ch.counts["range:lost_dead_zone"] == 1
    assert [e.detail for e in ch.events if e.kind == "lost_dead_zone"] == ["ping"]
    assert len(got) == 1
    assert isinstance(got[0][2], RangeMeasurement)
    assert got[0][2].t > 80.0


def test_dead_zone_after_a_leg_opens_only_when_that_vehicle_completes_that_leg() -> None:
    zone = DeadZone(after_leg=4, vehicle="lv", duration_s=60.0)
    ch = channel(dead_zones=(zone,))
    got = step_through(ch, 15.0, {10: [("status_request", "fv", "lv", None)]})
    assert len(got) == 1  # no zone yet
    ch.note_leg_completed("lv", 3, 15.0)
    ch.note_leg_completed("fv", 4, 15.0)
    assert ch.state(15.0) == "idle"
    assert "dead_zone_opened" not in kinds(ch.events)
    ch.note_leg_completed("lv", 4, 20.0)
    opened = [e for e in ch.events if e.kind == "dead_zone_opened"]
    assert len(opened) == 1
    assert (opened[0].t, opened[0].src, opened[0].detail) == (20.0, "lv", "60 s")
    assert ch.state(19.99) == "idle"
    assert ch.state(20.0) == "dead_zone"
    assert ch.state(79.99) == "dead_zone"
    assert ch.state(80.0) == "idle"
    got = step_through(
        ch,
        100.0,
        {300: [("status_request", "fv", "lv", None)], 850: [("status", "lv", "fv", report(85.0))]},
        k_start=151,
    )
    assert ch.counts["status_request:lost_dead_zone"] == 1
    assert len(got) == 1
    assert isinstance(got[0][2], StatusReport)
    assert got[0][2].t_received == pytest.approx(85.0 + 2.2, abs=1e-6)


# --- half duplex and the queue ----------------------------------------------------------------


def test_a_status_packet_waits_for_the_ranging_cycle_to_end() -> None:
    ch = channel()
    step_through(ch, 1.4, {10: [("range", "fv", "lv", None)]})
    assert ch.state(1.5) == "busy"
    assert ch.send("status", "lv", "fv", 1.5, report(1.5))
    assert ch.events[-1].kind == "queued"
    assert ch.events[-1].t == 1.5
    got = step_through(ch, 10.0, k_start=15)
    ranging_end = 1.0 + 3.0
    (t_sent,) = sent_times(ch.events, "status")
    assert t_sent >= ranging_end - 1e-9
    assert t_sent == pytest.approx(ranging_end, abs=1e-9)
    msgs = [m for _, _, m in got]
    assert [type(m) for m in msgs] == [RangeMeasurement, StatusReport]
    status = msgs[1]
    assert isinstance(status, StatusReport)
    assert status.t_received == pytest.approx(ranging_end + 2.2, abs=1e-6)


def test_packets_queued_while_busy_go_out_back_to_back_in_fifo_order() -> None:
    ch = channel()
    step_through(
        ch,
        20.0,
        {
            10: [("status_request", "fv", "lv", None)],
            11: [("status", "lv", "fv", report(1.1)), ("range", "fv", "lv", None)],
            12: [("status_request", "lv", "fv", None)],
        },
    )
    sent = [(e.packet, e.src, round(e.t, 6)) for e in ch.events if e.kind == "sent"]
    first = 1.0 + 2.2
    assert sent == [
        ("status_request", "fv", 1.0),
        ("status", "lv", round(first, 6)),
        ("range", "fv", round(first + 2.2, 6)),
        ("status_request", "lv", round(first + 2.2 + 3.0, 6)),
    ]
    # never two packets on the channel at once
    assert kinds(ch.events).count("queued") == 3


def test_a_full_queue_drops_the_packet_per_sender() -> None:
    ch = channel(queue_length=2)
    step_through(ch, 1.0, {10: [("range", "fv", "lv", None)]})
    assert ch.state(1.2) == "busy"
    assert ch.send("status_request", "fv", "lv", 1.2)
    assert ch.send("status_request", "fv", "lv", 1.2)
    assert not ch.send("status_request", "fv", "lv", 1.2)
    assert ch.events[-1] == CommsEvent(1.2, "dropped_queue_full", "status_request", "fv", "lv")
    assert ch.counts["status_request:dropped_queue_full"] == 1
    # the other vehicle's modem has its own queue
    assert ch.send("status", "lv", "fv", 1.3, report(1.3))
    step_through(ch, 30.0, k_start=14)
    assert [(e.packet, e.src) for e in ch.events if e.kind == "sent"] == [
        ("range", "fv"),
        ("status_request", "fv"),
        ("status_request", "fv"),
        ("status", "lv"),
    ]
    assert ch.counts["status_request:delivered"] == 2
    # a queue slot frees once its packet is on the air
    assert ch.send("status_request", "fv", "lv", 30.1)


# --- start times ------------------------------------------------------------------------------


def test_packet_queued_on_an_idle_channel_starts_at_its_queue_time() -> None:
    # The engine's order: behaviours send at t, the channel is advanced to t + dt.
    ch = channel()
    ch.advance(0.9, KIN)
    assert ch.send("status_request", "fv", "lv", 0.9)
    got = step_through(ch, 5.0, k_start=10)
    assert sent_times(ch.events) == [pytest.approx(0.9, abs=1e-9)]
    (msg,) = [m for _, _, m in got]
    assert isinstance(msg, StatusRequest)
    assert msg.t_sent == pytest.approx(0.9, abs=1e-9)
    assert msg.t_received == pytest.approx(0.9 + 2.2, abs=1e-9)


def test_coarse_steps_keep_the_exact_channel_timeline() -> None:
    # Advancing in big steps must give the same times as stepping finely.
    ch = channel()
    ch.send("status_request", "fv", "lv", 0.0)
    ch.send("status_request", "lv", "fv", 4.0)
    first = ch.advance(4.0, KIN)
    second = ch.advance(20.0, KIN)
    assert [(e.kind, round(e.t, 6)) for e in ch.events] == [
        ("sent", 0.0),
        ("delivered", 2.2),
        ("sent", 4.0),
        ("delivered", 6.2),
    ]
    assert [m.t_received for _, m in first] == [pytest.approx(2.2)]  # type: ignore[union-attr]
    assert [m.t_received for _, m in second] == [pytest.approx(6.2)]  # type: ignore[union-attr]


# --- determinism ------------------------------------------------------------------------------


def noisy_run(seed: int) -> tuple[list[CommsEvent], list[tuple[float, str, Delivery]]]:
    ch = channel(seed, range_sigma_m=1.0, p_spurious=0.2, max_spurious_m=20.0, loss_probability=0.2)
    sends: dict[int, list[Send]] = {}
    for j in range(40):
        sends[40 * j] = [("range", "fv", "lv", None), ("status_request", "fv", "lv", None)]
        sends[40 * j + 5] = [("status", "lv", "fv", report(4.0 * j + 0.5))]
    got = step_through(ch, 170.0, sends)
    return ch.events, got


def test_same_seed_same_calls_give_identical_events() -> None:
    events_a, got_a = noisy_run(42)
    events_b, got_b = noisy_run(42)
    assert len(events_a) > 100
    assert events_a == events_b
    assert got_a == got_b
    assert {"lost", "delivered", "queued"} <= set(kinds(events_a))


def test_a_different_seed_gives_different_ranges() -> None:
    ranges_a = [m.range_m for _, _, m in noisy_run(42)[1] if isinstance(m, RangeMeasurement)]
    ranges_b = [m.range_m for _, _, m in noisy_run(43)[1] if isinstance(m, RangeMeasurement)]
    assert ranges_a
    assert ranges_b
    assert ranges_a[: min(len(ranges_a), len(ranges_b))] != ranges_b[: min(len(ranges_a), len(ranges_b))]
    assert not set(ranges_a) & set(ranges_b)


# --- validation -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"range_sigma_m": -1.0}, r"range_sigma_m=-1\.0 m must be > 0"),
        ({"range_sigma_m": 0.0}, r"range_sigma_m=0\.0 m must be > 0"),
        ({"range_sigma_m": math.nan}, r"range_sigma_m=nan m is not a finite number"),
        ({"p_spurious": 1.5}, r"p_spurious=1\.5 is outside \[0, 1\]"),
        ({"p_spurious": -0.1}, r"p_spurious=-0\.1 is outside \[0, 1\]"),
        ({"loss_probability": 1.01}, r"loss_probability=1\.01 is outside \[0, 1\]"),
        ({"loss_probability": -0.5}, r"loss_probability=-0\.5 is outside \[0, 1\]"),
        ({"max_spurious_m": -2.0}, r"max_spurious_m=-2\.0 m must be >= 0"),
        ({"sound_speed_mps": 0.0}, r"sound_speed_mps=0\.0 m/s must be > 0"),
        ({"packet_duration_s": -1.0}, r"packet_duration_s=-1\.0 s must be >= 0"),
        ({"ranging_cycle_s": -3.0}, r"ranging_cycle_s=-3\.0 s must be >= 0"),
        ({"loss_half_range_m": -1.0}, r"loss_half_range_m=-1\.0 m must be >= 0"),
        ({"max_range_m": 0.0}, r"max_range_m=0\.0 m must be > 0"),
        ({"queue_length": 0}, r"queue_length=0 must be an integer >= 1"),
        ({"queue_length": 2.0}, r"queue_length=2\.0 must be an integer >= 1"),
    ],
)
def test_modem_config_rejects_bad_values_naming_the_field(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        ModemConfig(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"start_s": 10.0, "after_leg": 4, "vehicle": "lv"}, "exactly one of start_s or after_leg"),
        ({}, "exactly one of start_s or after_leg"),
        ({"after_leg": 4}, "needs the vehicle"),
        ({"start_s": -1.0}, r"start_s=-1\.0 s must be >= 0"),
        ({"start_s": 0.0, "duration_s": 0.0}, r"duration_s=0\.0 s must be > 0"),
        ({"after_leg": 0, "vehicle": "lv"}, r"after_leg=0 must be an integer >= 1"),
    ],
)
def test_dead_zone_rejects_bad_values_naming_the_field(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        DeadZone(**kwargs)  # type: ignore[arg-type]


def test_defaults_are_micro_modem_like() -> None:
    cfg = ModemConfig()
    assert (cfg.packet_duration_s, cfg.ranging_cycle_s, cfg.range_sigma_m) == (2.0, 3.0, 1.0)
    assert cfg.loss_rate(1000.0) == 0.0
    assert DeadZone(start_s=0.0).duration_s == 60.0

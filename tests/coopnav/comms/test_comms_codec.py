"""Status reports and range requests through every frame format and back."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import float_tolerance, monte_carlo_tolerance

from coopnav.comms import (
    FLOAT64,
    FORMATS,
    MICROMODEM_32,
    MINI_96,
    Addresses,
    Field,
    FrameFormat,
    decode,
    encode_report,
    encode_request,
    frame_format,
)
from coopnav.errors import CodecError, MessageError
from coopnav.frames import wrap_angle
from coopnav.messages import StatusReport, StatusRequest

FLEET = Addresses(("lv", "fv", "fv2"))
PACKED = (MICROMODEM_32, MINI_96)
#: A mission's reach for the random reports: well inside micromodem32's 83 km.
REACH_M = 20_000.0
#: Half a quantum, plus the rounding of value / quantum * quantum on values of the field's size.
N_OPS = 4


def _reports(n: int, seed: int = 7) -> list[StatusReport]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        t = float(rng.uniform(0.0, 30 * 86_400.0))
        wp: list[tuple[float, float] | None] = []
        for _ in range(2):
            wp_n, wp_e = map(float, rng.uniform(-REACH_M, REACH_M, 2))
            wp.append((wp_n, wp_e) if rng.random() < 0.7 else None)
        north, east = map(float, rng.uniform(-REACH_M, REACH_M, 2))
        depth, course, speed = (float(rng.uniform(lo, hi)) for lo, hi in ((-1.0, 6000.0), (-10.0, 10.0), (0.0, 5.0)))
        vehicle = str(rng.choice(FLEET.vehicles))
        out.append(StatusReport(t, t + float(rng.uniform(0.0, 30.0)), vehicle, north, east, depth, course, speed,
                                wp[0], wp[1]))  # fmt: skip
    return out


def _close(f: Field, got: float, want: float) -> bool:
    return abs(got - want) <= f.quantum / 2.0 + float_tolerance(max(abs(want), f.quantum), N_OPS)


def test_float64_round_trips_exactly() -> None:
    for r in _reports(200):
        assert decode(encode_report(r, FLOAT64, FLEET), FLOAT64, FLEET, r.t_received) == r
    q = StatusRequest(12.25, 13.5, "fv", "lv")
    assert decode(encode_request(q, FLOAT64, FLEET), FLOAT64, FLEET, 13.5) == q


@pytest.mark.parametrize("fmt", PACKED, ids=lambda f: f.name)
def test_a_packed_frame_keeps_every_field_within_half_a_quantum(fmt: FrameFormat) -> None:
    for r in _reports(500):
        frame = encode_report(r, fmt, FLEET)
        assert len(frame) == fmt.frame_bytes
        got = decode(frame, fmt, FLEET, r.t_received)
        assert isinstance(got, StatusReport)
        assert (got.vehicle, got.t_received) == (r.vehicle, r.t_received)
        assert got.t_sent <= got.t_received
        for f, a, b in ((fmt.t_sent, got.t_sent, r.t_sent), (fmt.north, got.north, r.north),
                        (fmt.east, got.east, r.east), (fmt.depth, got.depth, r.depth),
                        (fmt.speed, got.speed, r.speed)):  # fmt: skip
            assert _close(f, a, b), (f.name, a, b)
        assert abs(wrap_angle(got.course - r.course)) <= fmt.course.quantum / 2.0 + float_tolerance(math.pi, N_OPS)
        for g, w in ((got.current_wp, r.current_wp), (got.next_wp, r.next_wp)):
            assert (g is None) == (w is None)
            if g is not None and w is not None:
                assert all(_close(fmt.waypoint, a, b) for a, b in zip(g, w, strict=True))


@pytest.mark.parametrize("fmt", PACKED, ids=lambda f: f.name)
def test_a_request_round_trips(fmt: FrameFormat) -> None:
    got = decode(encode_request(StatusRequest(3600.004, 3601.0, "fv2", "lv"), fmt, FLEET), fmt, FLEET, 3601.0)
    assert isinstance(got, StatusRequest)
    assert (got.src, got.dst, got.t_received) == ("fv2", "lv", 3601.0)
    assert _close(fmt.t_sent, got.t_sent, 3600.004)


def test_the_send_time_survives_its_fields_wrap() -> None:
    period = MICROMODEM_32.t_sent.span
    assert period == pytest.approx(2**24 * 0.01)
    for t_sent, latency in ((period - 0.5, 3.0), (3 * period + 1.0, 0.0), (5.0 * period, period / 2.0 - 1.0)):
        r = StatusReport(t_sent, t_sent + latency, "lv", 0.0, 0.0, 0.0, 0.0, 0.0)
        got = decode(encode_report(r, MICROMODEM_32, FLEET), MICROMODEM_32, FLEET, r.t_received)
        assert _close(MICROMODEM_32.t_sent, got.t_sent, t_sent)


def test_rounding_never_puts_the_send_after_the_arrival() -> None:
    r = StatusReport(10.006, 10.006, "lv", 0.0, 0.0, 0.0, 0.0, 0.0)  # rounds up to 10.01
    assert decode(encode_report(r, MICROMODEM_32, FLEET), MICROMODEM_32, FLEET, 10.006).t_sent == 10.006


def test_a_clock_error_is_refused_by_name() -> None:
    r = StatusReport(100.0, 100.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(MessageError, match=r"received at t=95\.0 before it was sent at t=100\.0; check the two clocks"):
        decode(encode_report(r, MICROMODEM_32, FLEET), MICROMODEM_32, FLEET, 95.0)


def test_the_rounding_sigma_is_the_uniform_errors() -> None:
    f = MICROMODEM_32.north
    values = np.random.default_rng(3).uniform(-REACH_M, REACH_M, 20_000)
    errors = np.array([f.decode(f.encode(float(v), "test")) - v for v in values])
    # The mean square of a uniform error on one quantum: q**2 / 12, its spread sqrt(mu4 - sigma**4).
    spread = f.quantum**2 * math.sqrt(1.0 / 80.0 - 1.0 / 144.0)
    assert float(np.mean(errors**2)) == pytest.approx(f.sigma**2, abs=monte_carlo_tolerance(spread, values.size))
    assert MICROMODEM_32.position_sigma_m(0.0) == pytest.approx(f.sigma)
    assert MICROMODEM_32.position_sigma_m(1.5) > MICROMODEM_32.position_sigma_m(0.0)
    assert FLOAT64.position_sigma_m(1.5) == 0.0


def test_every_format_fits_its_frame() -> None:
    assert MICROMODEM_32.report_bits <= 32 * 8
    assert MINI_96.report_bits <= 96 * 8
    assert set(FORMATS) == {"micromodem32", "mini96", "float64"}
    assert len(encode_report(_reports(1)[0], FLOAT64, FLEET)) <= FLOAT64.frame_bytes


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: encode_report(StatusReport(0.0, 0.0, "lv", 9.0e4, 0.0, 0.0, 0.0, 0.0), MICROMODEM_32, FLEET),
         r"^micromodem32 StatusReport from lv: north=90000\.0 m is beyond its 24-bit field \(\+-83886\.1 m in steps "
         r"of 0\.01\); use a larger frame format, or a mission datum nearer the vehicles$"),
        (lambda: encode_report(StatusReport(0.0, 0.0, "lv", 0.0, 0.0, 0.0, 0.0, 25.0), MICROMODEM_32, FLEET),
         r"^micromodem32 StatusReport from lv: speed=25\.0 m/s is beyond its 11-bit field \(0 to 20\.47 m/s"),
        (lambda: encode_report(StatusReport(0.0, 0.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0, (1.0, 2.0e5)), MICROMODEM_32,
                               FLEET),
         r"^micromodem32 StatusReport from lv: current_wp east=200000\.0 m is beyond its 22-bit field"),
        (lambda: encode_report(StatusReport(0.0, 0.0, "auv9", 0.0, 0.0, 0.0, 0.0, 0.0), MICROMODEM_32, FLEET),
         r"^micromodem32: vehicle 'auv9' has no modem address; add it to Addresses$"),
        (lambda: encode_request(StatusRequest(0.0, 0.0, "v64", "v0"), MICROMODEM_32,
                                Addresses(tuple(f"v{i}" for i in range(70)))),
         r"^micromodem32: vehicle 'v64' has address 64, beyond the format's 6-bit addresses \(< 64\); use a larger"),
        (lambda: decode(encode_report(_reports(1)[0], MINI_96, FLEET)[:20], MINI_96, FLEET, 1e6),
         r"^the frame ends \d+ bits early; it was cut short in transit$"),
        (lambda: decode(b"\xf0" + bytes(31), MICROMODEM_32, FLEET, 0.0),
         r"^micromodem32: frame kind 15 is neither a report \(1\) nor a request \(2\); is the link's format"),
        (lambda: decode(encode_request(StatusRequest(0.0, 0.0, "v9", "v0"), MICROMODEM_32,
                                       Addresses(tuple(f"v{i}" for i in range(10)))), MICROMODEM_32, FLEET, 0.0),
         r"^micromodem32: a frame names address 9, and the fleet has 3$"),
        (lambda: decode(b"", FLOAT64, FLEET, 0.0), r"^float64: an empty frame; nothing to decode$"),
        (lambda: decode(encode_report(_reports(1)[0], FLOAT64, FLEET)[:30], FLOAT64, FLEET, 1e7),
         r"^float64: the frame ends \d+ bytes early; it was cut short$"),
        (lambda: Addresses(("lv", "fv", "lv")), r"^Addresses: 'lv' given twice; give each vehicle once$"),
        (lambda: frame_format("wifi"), r"^frame format 'wifi' is unknown; use one of micromodem32, mini96, float64$"),
        (lambda: Field("x", 0, 1.0), r"^field x: bits=0 must be 1 to 64$"),
        (lambda: Field("x", 8, float("nan")), r"^field x: quantum=nan must be a positive number$"),
        (lambda: Field("x", 8, 1.0).encode(float("inf"), "f"), r"^f: x=inf is not a finite number; no frame can"),
        (lambda: FrameFormat("tiny", 4, 6, *(MICROMODEM_32.t_sent,) * 7),
         r"^frame format tiny: a report needs \d+ bits, more than its 4 bytes; narrow a field or enlarge the frame$"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line(call: object, match: str) -> None:
    with pytest.raises(CodecError, match=match):
        call()  # type: ignore[operator]

"""Vehicle kinematics: first-order speed and heading, turn-rate limit, midpoint integration."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.errors import ConfigError
from coopnav.frames import wrap_angle, wrap_scalar
from sim.vehicle import VehicleParams, VehicleState, step

DT = 0.1


@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
@example(math.pi)
@example(-math.pi)
@example(math.nextafter(-math.pi, -math.inf))  # the modulo rounds this onto +pi
@example(3 * math.pi)
@settings(max_examples=300, deadline=None, derandomize=True, database=None)
def test_wrap_heading_is_wrap_angle_on_floats(theta: float) -> None:
    got = wrap_scalar(theta)
    assert got != math.pi
    assert got == float(wrap_angle(theta))
    assert -math.pi <= got < math.pi


def test_speed_reaches_63_percent_of_the_command_after_one_time_constant() -> None:
    params = VehicleParams(speed_time_constant_s=3.0)
    state = VehicleState.start(params, 0.0, 0.0, 0.0, speed=0.5)
    for _ in range(30):  # 3.0 s
        step(state, params, 0.0, 1.5, DT)
    assert state.speed == pytest.approx(0.5 + (1.5 - 0.5) * (1.0 - math.exp(-1.0)), rel=1e-12)
    assert (state.speed - 0.5) / (1.5 - 0.5) == pytest.approx(0.632, abs=5e-4)
    assert state.t == pytest.approx(3.0)


@pytest.mark.parametrize(("command", "clamped"), [(5.0, 2.0), (-1.0, 0.3), (1.0, 1.0)])
def test_speed_converges_to_the_clamped_command(command: float, clamped: float) -> None:
    params = VehicleParams(min_speed_mps=0.3, max_speed_mps=2.0)
    state = VehicleState.start(params, 0.0, 0.0, 0.0, speed=1.2)
    for _ in range(600):  # 20 time constants
        step(state, params, 0.0, command, DT)
    assert state.speed == pytest.approx(clamped, abs=1e-6)


@pytest.mark.parametrize("target_deg", [170.0, -170.0])
def test_turn_rate_never_exceeds_the_limit_and_is_reached(target_deg: float) -> None:
    params = VehicleParams(max_turn_rate_dps=12.0, heading_time_constant_s=1.5)
    state = VehicleState.start(params, 0.0, 0.0, 0.0, speed=1.0)
    rates = []
    for _ in range(400):  # ~13 s saturated, then the exponential tail
        before = state.heading
        step(state, params, math.radians(target_deg), 1.0, DT)
        rates.append(math.degrees(wrap_scalar(state.heading - before)) / DT)
    assert max(abs(r) for r in rates) <= 12.0 + 1e-9
    assert rates[0] == pytest.approx(math.copysign(12.0, target_deg))  # a 170 deg error saturates the limit
    assert state.heading == pytest.approx(math.radians(target_deg), abs=1e-6)


def test_small_heading_error_decays_with_the_heading_time_constant() -> None:
    params = VehicleParams(max_turn_rate_dps=12.0, heading_time_constant_s=1.5)
    state = VehicleState.start(params, 0.0, 0.0, 0.0, speed=1.0)
    for _ in range(15):  # 1.5 s, never rate limited: 10 deg/1.5 s < 12 deg/s
        step(state, params, math.radians(10.0), 1.0, DT)
    assert math.degrees(state.heading) == pytest.approx(10.0 * (1.0 - math.exp(-1.0)), rel=1e-9)


def test_due_east_at_constant_speed_moves_speed_dt_per_step() -> None:
    params = VehicleParams()
    state = VehicleState.start(params, 10.0, -4.0, math.pi / 2, speed=1.5)
    for i in range(1, 101):
        step(state, params, math.pi / 2, 1.5, DT)
        # i steps, each a sine or cosine (LIBM_ULPS), its products and the running sum, on
        # positions of at most 11 m (1.7 pm after 100 steps); one step too many or few is 0.15 m.
        tol = float_tolerance(max(abs(state.east), abs(state.north)), i * (LIBM_ULPS + 3))
        assert state.east == pytest.approx(-4.0 + 1.5 * DT * i, abs=tol)
        assert state.north == pytest.approx(10.0, abs=tol)
    assert state.speed == 1.5
    assert state.depth == params.depth_m


def test_heading_wraps_across_pi_the_short_way() -> None:
    params = VehicleParams()
    state = VehicleState.start(params, 0.0, 0.0, math.radians(170.0), speed=1.0)
    headings = []
    for _ in range(300):
        step(state, params, math.radians(-170.0), 1.0, DT)
        headings.append(math.degrees(state.heading))
    assert headings[-1] == pytest.approx(-170.0, abs=1e-6)
    # Short way: through 180, never back through 0 (where |heading| < 170).
    assert all(abs(h) >= 170.0 - 1e-9 for h in headings)
    assert all(-math.pi <= math.radians(h) < math.pi for h in headings)
    # It turned to starboard (east of south): the first step increased the heading.
    assert headings[0] > 170.0


def test_midpoint_integration_follows_the_turning_circle() -> None:
    # Saturated turn at constant speed: the true path is a circle of radius v / r.
    params = VehicleParams(max_turn_rate_dps=10.0)
    state = VehicleState.start(params, 0.0, 0.0, 0.0, speed=1.0)
    rate = math.radians(10.0)
    for _ in range(90):  # 9 s at 10 deg/s = 90 deg
        step(state, params, math.radians(179.0), 1.0, DT)  # (exactly pi wraps to -pi: port)
    radius = 1.0 / rate
    # Starting north, turning starboard round the centre (0, radius).
    assert state.north == pytest.approx(radius * math.sin(math.radians(90.0)), abs=1e-4)
    assert state.east == pytest.approx(radius * (1.0 - math.cos(math.radians(90.0))), abs=1e-4)


def test_start_wraps_the_heading_and_takes_the_depth() -> None:
    params = VehicleParams(depth_m=12.5)
    state = VehicleState.start(params, 1.0, 2.0, 3 * math.pi / 2, speed=0.5, t=7.0)
    assert state.heading == pytest.approx(-math.pi / 2)
    assert (state.t, state.north, state.east, state.speed, state.depth) == (7.0, 1.0, 2.0, 0.5, 12.5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"min_speed_mps": -0.1}, r"min_speed_mps=-0.1 m/s must be >= 0"),
        ({"max_speed_mps": 0.0}, r"max_speed_mps=0.0 m/s must be > 0"),
        ({"min_speed_mps": 2.5}, r"min_speed_mps=2.5 m/s exceeds max_speed_mps=2.0 m/s"),
        ({"speed_time_constant_s": 0.0}, r"speed_time_constant_s=0.0 s must be > 0"),
        ({"max_turn_rate_dps": -1.0}, r"max_turn_rate_dps=-1.0 deg/s must be > 0"),
        ({"max_turn_rate_dps": 400.0}, r"max_turn_rate_dps=400.0 deg/s is outside \[0, 360\]"),
        ({"heading_time_constant_s": float("nan")}, r"heading_time_constant_s=nan s is not a finite number"),
        ({"depth_m": -1.0}, r"depth_m=-1.0 m must be >= 0"),
    ],
)
def test_params_validation_names_the_field(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        VehicleParams(**kwargs)


def test_start_validation_names_the_value() -> None:
    with pytest.raises(ConfigError, match=r"speed=-1.0 m/s must be >= 0"):
        VehicleState.start(VehicleParams(), 0.0, 0.0, 0.0, speed=-1.0)
    with pytest.raises(ConfigError, match=r"north=inf m is not a finite number"):
        VehicleState.start(VehicleParams(), math.inf, 0.0, 0.0)

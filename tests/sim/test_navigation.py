"""DR error model: bias and scale error rates, exactness without errors, determinism, random walk."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import LIBM_ULPS, float_tolerance, monte_carlo_tolerance, std_tolerance

from coopnav.errors import ConfigError
from sim.navigation import DeadReckoner, NavErrorConfig, steady_error_rate_percent_dt
from sim.vehicle import VehicleParams, VehicleState, step

DT = 0.1
TWO_HOURS_STEPS = 72_000


def _straight_leg(config: NavErrorConfig, heading: float, speed: float, steps: int) -> tuple[float, float, float]:
    """DR a straight leg; returns the DR error (north, east) and the distance travelled."""
    dr = DeadReckoner(config, 0.0, 0.0, np.random.default_rng(0), heading0=heading, speed0=speed)
    for _ in range(steps):
        dr.step(heading, speed, DT)
    distance = speed * DT * steps
    return dr.north - distance * math.cos(heading), dr.east - distance * math.sin(heading), distance


def test_steady_error_rate_formula() -> None:
    assert steady_error_rate_percent_dt(NavErrorConfig(compass_bias_deg=1.5)) == pytest.approx(2.618, abs=5e-4)
    assert steady_error_rate_percent_dt(NavErrorConfig(speed_scale_error=0.02)) == pytest.approx(2.0)
    assert steady_error_rate_percent_dt(NavErrorConfig()) == 0.0
    s, b = 0.03, math.radians(-2.0)
    closed = 100.0 * math.sqrt((1 + s) ** 2 - 2 * (1 + s) * math.cos(b) + 1)
    assert steady_error_rate_percent_dt(NavErrorConfig(compass_bias_deg=-2.0, speed_scale_error=s)) == pytest.approx(
        closed, rel=1e-9
    )


def test_compass_bias_gives_2_618_percent_dt_on_a_two_hour_leg() -> None:
    config = NavErrorConfig(compass_bias_deg=1.5)
    # The real chain: vehicle model holding heading 30 deg at 1.5 m/s for 2 h.
    vp = VehicleParams()
    heading = math.radians(30.0)
    truth = VehicleState.start(vp, 0.0, 0.0, heading, speed=1.5)
    dr = DeadReckoner(config, 0.0, 0.0, np.random.default_rng(0), heading0=heading, speed0=1.5)
    for _ in range(TWO_HOURS_STEPS):
        step(truth, vp, heading, 1.5, DT)
        dr.step(truth.heading, truth.speed, DT)
    distance = 1.5 * 7200.0
    error = math.hypot(dr.north - truth.north, dr.east - truth.east)
    rate = 100.0 * error / distance
    assert rate == pytest.approx(2.618, abs=0.1)
    # Exactly the chord, up to the rounding of two 72 000-step integrations (each step a sine or
    # cosine, its products and the sum): relative 2.2e-10 (a lagging speed or heading is 1e-4).
    steps_rel = 2.0 * float_tolerance(1.0, TWO_HOURS_STEPS * (LIBM_ULPS + 3))
    assert rate == pytest.approx(steady_error_rate_percent_dt(config), rel=steps_rel)
    # A positive bias rotates the DR track clockwise: it ends up to starboard of the truth.
    starboard = -(dr.north - truth.north) * math.sin(heading) + (dr.east - truth.east) * math.cos(heading)
    assert starboard > 0.0
    assert dr.bias == pytest.approx(math.radians(1.5))
    assert dr.measured_heading == pytest.approx(heading + math.radians(1.5))


def test_speed_scale_error_gives_2_percent_dt_along_track() -> None:
    heading = math.radians(-120.0)
    steps = 10_000
    err_n, err_e, distance = _straight_leg(NavErrorConfig(speed_scale_error=0.02), heading, 1.5, steps)
    along = err_n * math.cos(heading) + err_e * math.sin(heading)
    cross = -err_n * math.sin(heading) + err_e * math.cos(heading)
    # The DR's steps round as in the test above, on positions up to the leg's length; the error is
    # 2 % of that, so relative to it 50 times more (1.5e-9; a wrong scale convention, 1 + s or
    # 1 / (1 - s), is 2e-4 off), and across it the rounding itself (0.23 um; a turn is metres).
    rounding = float_tolerance(1.0, steps * (LIBM_ULPS + 3))
    assert 100.0 * along / distance == pytest.approx(2.0, rel=rounding / 0.02)
    assert cross == pytest.approx(0.0, abs=rounding * distance)


def test_error_free_dr_equals_the_truth() -> None:
    vp = VehicleParams()
    truth = VehicleState.start(vp, 5.0, -3.0, 0.2, speed=0.0)
    dr = DeadReckoner(NavErrorConfig(), 5.0, -3.0, np.random.default_rng(0), heading0=0.2, speed0=0.0)
    # Accelerate, turn through +-pi and back: every branch of the integration.
    for i in range(6000):
        cmd = math.radians(179.0) if i < 3000 else math.radians(-100.0)
        step(truth, vp, cmd, 1.8, DT)
        dr.step(truth.heading, truth.speed, DT)
        assert dr.measured_heading == truth.heading
        assert dr.measured_speed == truth.speed
    assert dr.north == pytest.approx(truth.north, abs=1e-9)
    assert dr.east == pytest.approx(truth.east, abs=1e-9)
    # On a straight leg the arithmetic is the same, so the match is exact.
    err_n, err_e, _ = _straight_leg(NavErrorConfig(), 0.0, 1.5, 1000)
    assert err_n == pytest.approx(0.0, abs=1e-9)
    assert err_e == 0.0


def test_first_step_without_a_start_sample_uses_its_own_measurement() -> None:
    dr = DeadReckoner(NavErrorConfig(), 0.0, 0.0, np.random.default_rng(0))
    dr.step(math.pi / 2, 2.0, 0.5)
    assert (dr.north, dr.east) == pytest.approx((0.0, 1.0))
    dr.step(math.pi / 2, 2.0, 0.5)
    assert (dr.north, dr.east) == pytest.approx((0.0, 2.0))


NOISY = NavErrorConfig(compass_bias_deg=0.5, bias_walk_deg_per_sqrt_h=1.0, heading_noise_deg=0.5, speed_noise_mps=0.05)


def _noisy_track(seed: int, steps: int = 3000) -> list[tuple[float, float]]:
    dr = DeadReckoner(NOISY, 0.0, 0.0, np.random.default_rng(seed), heading0=0.0, speed0=1.5)
    track = []
    for _ in range(steps):  # crosses two draw blocks
        dr.step(0.0, 1.5, DT)
        track.append((dr.north, dr.east))
    return track


def test_same_seed_same_track_different_seed_different() -> None:
    assert _noisy_track(7) == _noisy_track(7)
    assert _noisy_track(7) != _noisy_track(8)


def test_noise_free_config_draws_nothing() -> None:
    rng = np.random.default_rng(3)
    state_before = rng.bit_generator.state
    dr = DeadReckoner(NavErrorConfig(compass_bias_deg=2.0, speed_scale_error=0.1), 0.0, 0.0, rng)
    for _ in range(100):
        dr.step(0.0, 1.0, DT)
    assert rng.bit_generator.state == state_before


def test_noise_statistics_and_non_negative_speed() -> None:
    config = NavErrorConfig(heading_noise_deg=2.0, speed_noise_mps=0.5)
    dr = DeadReckoner(config, 0.0, 0.0, np.random.default_rng(11))
    headings, speeds = [], []
    for _ in range(5000):
        dr.step(0.0, 0.2, DT)
        headings.append(dr.measured_heading)
        speeds.append(dr.measured_speed)
    assert min(speeds) == 0.0  # 0.2 m/s with 0.5 m/s noise: often clamped
    # Z_MONTE_CARLO standard errors (``tolerances``): a normal sample's standard deviation has
    # sigma / sqrt(2 (n - 1)), its mean sigma / sqrt(n).
    sigma = math.radians(2.0)
    assert np.std(headings) == pytest.approx(sigma, abs=std_tolerance(sigma, len(headings)))
    assert np.mean(headings) == pytest.approx(0.0, abs=monte_carlo_tolerance(sigma, len(headings)))
    assert dr.bias == 0.0  # white noise does not move the bias


def test_heading_noise_is_independent_of_the_bias_walk() -> None:
    config = NavErrorConfig(bias_walk_deg_per_sqrt_h=30.0, heading_noise_deg=1.0, speed_noise_mps=0.1)
    dr = DeadReckoner(config, 0.0, 0.0, np.random.default_rng(5))
    noise, increments, speed_noise = [], [], []
    previous_bias = dr.bias
    for _ in range(3000):
        dr.step(0.0, 1.0, DT)  # 1 m/s is 10 sigma from the clamp at 0
        noise.append(dr.measured_heading - dr.bias)
        increments.append(dr.bias - previous_bias)
        speed_noise.append(dr.measured_speed - 1.0)
        previous_bias = dr.bias
    # Z_MONTE_CARLO standard errors: sigma / sqrt(2 (n - 1)) for a normal sample's standard deviation.
    n = len(noise)
    for sample, sigma in ((noise, math.radians(1.0)), (speed_noise, 0.1)):
        assert np.std(sample) == pytest.approx(sigma, abs=std_tolerance(sigma, n))
    # Independent pairs: a zero correlation's estimate has standard error 1 / sqrt(n) (0.018 here).
    corr_tol = monte_carlo_tolerance(1.0, n)
    assert abs(np.corrcoef(noise, increments)[0, 1]) < corr_tol
    assert abs(np.corrcoef(noise, speed_noise)[0, 1]) < corr_tol
    assert abs(np.corrcoef(increments, speed_noise)[0, 1]) < corr_tol


def test_bias_random_walk_variance_grows_as_sigma_squared_t() -> None:
    config = NavErrorConfig(bias_walk_deg_per_sqrt_h=3.0)
    sigma = math.radians(3.0) / 60.0  # rad/sqrt(s)
    assert config.bias_walk_rad_per_sqrt_s == pytest.approx(sigma)
    runs, steps, dt = 1000, 50, 2.0  # dt != 1 so sqrt(dt) is tested
    biases = np.empty(runs)
    halfway = np.empty(runs)
    for seed in range(runs):
        dr = DeadReckoner(config, 0.0, 0.0, np.random.default_rng(seed))
        for i in range(steps):
            dr.step(0.0, 1.0, dt)
            if i == steps // 2 - 1:
                halfway[seed] = dr.bias
        biases[seed] = dr.bias
    # Sample variance of 1000 normals: standard error var * sqrt(2 / (n - 1)) (4.5 %), and Z_MONTE_CARLO
    # of them (22 %) still fails a walk scaled by dt instead of sqrt(dt) (100 % off here).
    for sample, var in ((biases, sigma**2 * steps * dt), (halfway, sigma**2 * steps * dt / 2)):
        assert np.var(sample) == pytest.approx(var, abs=monte_carlo_tolerance(var * math.sqrt(2.0), runs - 1))
    assert abs(np.mean(biases)) < monte_carlo_tolerance(sigma * math.sqrt(steps * dt), runs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"compass_bias_deg": 200.0}, r"compass_bias_deg=200.0 deg is outside \[-180, 180\]"),
        ({"bias_walk_deg_per_sqrt_h": -0.1}, r"bias_walk_deg_per_sqrt_h=-0.1 deg/sqrt\(h\) must be >= 0"),
        ({"speed_scale_error": -1.0}, r"speed_scale_error=-1.0 must be > -1"),
        ({"speed_scale_error": float("nan")}, r"speed_scale_error=nan is not a finite number"),
        ({"heading_noise_deg": -1.0}, r"heading_noise_deg=-1.0 deg is outside \[0, 180\]"),
        ({"speed_noise_mps": -0.01}, r"speed_noise_mps=-0.01 m/s must be >= 0"),
    ],
)
def test_config_validation_names_the_field(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        NavErrorConfig(**kwargs)


def test_start_validation_names_the_value() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match=r"east0=nan m is not a finite number"):
        DeadReckoner(NavErrorConfig(), 0.0, math.nan, rng)
    with pytest.raises(ConfigError, match=r"speed0=-1.0 m/s must be >= 0"):
        DeadReckoner(NavErrorConfig(), 0.0, 0.0, rng, heading0=0.0, speed0=-1.0)

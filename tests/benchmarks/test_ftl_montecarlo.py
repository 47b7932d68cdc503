"""The FTL Monte Carlo: reproducible draws within their ranges, the rate bound, a short real flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import ftl_montecarlo as mc
from benchmarks.ftl_flight import Flight
from coopnav.parallel import ParallelConfig


def test_draws_are_reproducible_and_inside_their_ranges() -> None:
    draws = [mc.draw(i, 7600.0) for i in range(200)]
    assert draws[17] == mc.draw(17, 7600.0)
    assert len({d.loss_probability for d in draws}) == len(draws)  # each mission its own
    for d in draws:
        assert all(mc.DRIFT_PERCENT_DT[0] <= p <= mc.DRIFT_PERCENT_DT[1] for p in d.drift_percent_dt)
        assert mc.LOSS[0] <= d.loss_probability <= mc.LOSS[1]
        assert len(d.dead_zones_s) <= mc.MAX_DEAD_ZONES
        for start, length in d.dead_zones_s:
            assert mc.DEAD_ZONE_S[0] <= length <= mc.DEAD_ZONE_S[1]
            assert mc.DEAD_ZONE_AFTER_S <= start <= 7600.0 - length
    assert {len(d.dead_zones_s) for d in draws} == {0, 1, 2}


def test_a_missions_scenario_carries_its_draw() -> None:
    d, scenario = mc.mission(5, estimator="ekf", frame="micromodem32")
    assert scenario.simulation.seed == 6
    assert scenario.modem.loss_probability == d.loss_probability
    assert scenario.modem.frame == "micromodem32"
    assert [(z.start_s, z.duration_s) for z in scenario.modem.dead_zones] == list(d.dead_zones_s)
    for v, drift in zip(scenario.vehicle, d.drift_percent_dt, strict=True):
        cross = math.sin(math.radians(v.nav_error.compass_bias_deg))
        # The two parts make the drawn drift together.
        assert math.hypot(cross, v.nav_error.speed_scale_error) * 100.0 == pytest.approx(drift, rel=1e-12)
    ftl = next(v for v in scenario.vehicle if v.role == "ftl").ftl
    assert ftl is not None
    assert ftl.estimator == "ekf"


@pytest.mark.parametrize(("events", "hours", "bound"), [(0, 400.0, -math.log(0.05) / 400.0), (3, 10.0, 0.7754)])
def test_the_poisson_rate_bound(events: int, hours: float, bound: float) -> None:
    # k = 0: -ln(0.05) / T exactly; k = 3: chi2(0.95; 8) / 2 = 7.7537 events, over 10 h.
    assert mc.rate_upper_bound(events, hours) == pytest.approx(bound, rel=1e-4)


def test_summarise_counts_episodes_and_pools_separations() -> None:
    def flight(sep: list[float]) -> Flight:
        return Flight(np.array(sep), np.array([1.0] * len(sep)), messages=10, bytes_sent=320, hours=2.0,
                      status_requests=0, range_requests=0, procedures=0, d_min_m=8.0, wall_s=1.0,
                      series={})  # fmt: skip

    draws = [mc.draw(i, 7600.0) for i in range(2)]
    out = mc.summarise(draws, [flight([10.0, 3.0, 9.0, 2.0]), flight([12.0, 11.0, 10.0, 9.0])])
    assert (out["collisions"], out["missions_with_collision"], out["hours"]) == (2, [0], 4.0)
    assert out["collision_rate_upper_95_per_h"] == pytest.approx(mc.rate_upper_bound(2, 4.0))
    assert out["separation_m"]["min"] == 2.0
    assert out["min_separation_by_mission_m"] == [2.0, 9.0]
    assert (out["messages_per_hour"], out["bytes_per_hour"]) == (5.0, 160.0)


def test_a_short_monte_carlo_flies_every_mission() -> None:
    out = mc.monte_carlo(2, estimator="ekf", frame="micromodem32", duration_s=300.0,
                         parallel=ParallelConfig(executor="serial"))  # fmt: skip
    assert out["missions"] == 2
    assert out["hours"] == pytest.approx(2 * 300.0 / 3600.0, rel=0.01)
    # Every status frame and request is a whole 32-byte frame.
    assert out["bytes_per_hour"] > 0.0
    assert (out["bytes_per_hour"] / 32.0) == pytest.approx(round(out["bytes_per_hour"] * out["hours"] / 32.0)
                                                            / out["hours"])  # fmt: skip
    assert len(out["draws"]) == 2

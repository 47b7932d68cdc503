"""benchmarks.ftl_flight: changing a scenario's FTL vehicle, and one short flight."""

from __future__ import annotations

import pytest

from benchmarks.ftl_flight import fly, statistics, with_ftl
from sim.scenario import SCENARIOS_DIR, load_scenario

STAT_KEYS = {"mean_m", "sd_m", "min_m", "max_m", "collisions", "messages_per_hour", "bytes_per_hour"}


def test_with_ftl_changes_only_the_ftl_vehicle() -> None:
    base = load_scenario(SCENARIOS_DIR / "ftl-drift.toml")
    changed = with_ftl(base, estimator="ekf", follower={"status_timeout_s": 30.0})
    (lv0, fv0), (lv1, fv1) = base.vehicle, changed.vehicle
    assert lv1 == lv0
    assert (changed.simulation, changed.modem, changed.name) == (base.simulation, base.modem, base.name)
    assert fv0.ftl is not None
    assert fv1.ftl is not None
    assert (fv1.ftl.estimator, fv1.ftl.follower.status_timeout_s) == ("ekf", 30.0)
    assert fv1.ftl.follower.ftl == fv0.ftl.follower.ftl
    assert fv1.ftl.follower.range_check_period_s == fv0.ftl.follower.range_check_period_s == 30.0
    assert (fv1.name, fv1.start, fv1.nav_error, fv1.dynamics) == (fv0.name, fv0.start, fv0.nav_error, fv0.dynamics)


def test_fly_a_short_run_gives_the_statistics() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-raster.toml").with_overrides(duration_s=300.0)
    flight = fly(scenario)
    assert len(flight.separation_m) == 301
    assert flight.d_min_m == 8.0
    assert flight.hours == pytest.approx(300.0 / 3600.0)
    stats = statistics([flight])
    assert set(stats) >= STAT_KEYS
    assert stats["collisions"] == 0
    assert stats["min_m"] >= 8.0
    assert stats["min_m"] <= stats["mean_m"] <= stats["max_m"]
    assert stats["messages_per_hour"] == pytest.approx(flight.messages / flight.hours)
    assert stats["seeds"] == 1
    assert set(flight.series) == {"t", "sep", "err", "lv_n", "lv_e", "fv_n", "fv_e"}
    assert flight.series["t"][:3] == [0.0, 5.0, 10.0]

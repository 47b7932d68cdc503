"""Tests for benchmarks.foreign_bench: each hand-built log differs from the simulator as it says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import foreign_bench
from benchmarks.estimators_bench import PAIR, run_estimator
from coopnav.consistency import nees
from coopnav.estimators import registry
from coopnav.messages import NavSample, RangeMeasurement


def test_start_apart_puts_the_lv_dr_origin_40_m_off() -> None:
    c = foreign_bench.case("start-apart")
    # The correction is truth minus DR: at the first range (10 s in) it is the origin offset plus
    # the drift of 10 s: at most 1.58 m/s (LV) + 1.85 m/s (FV) for 10 s, times sin(3 deg) + 0.4 %.
    offset = -np.array(foreign_bench.START_OFFSET_M)
    assert math.hypot(*offset) == 40.0
    drift_bound = (1.58 + 1.85) * 10.0 * (math.sin(math.radians(3.0)) + 0.004)
    assert np.linalg.norm(c.truth[0] - offset) < drift_bound


def test_noise_x10_ranges_are_ten_times_noisier_than_stated() -> None:
    stated, true, every, _, _ = foreign_bench.LOGS["noise-x10"]
    assert true == 10 * stated
    ranges = [m for m in foreign_bench.case("noise-x10").stream if isinstance(m, RangeMeasurement)]
    assert {r.sigma_m for r in ranges} == {stated}
    assert len(ranges) == 3600 // every


def test_the_ground_robots_range_at_1_hz_with_5_cm_sigma_and_the_stream_is_time_ordered() -> None:
    c = foreign_bench.case("ugv-low-noise")
    ranges = [m for m in c.stream if isinstance(m, RangeMeasurement)]
    assert (len(ranges), ranges[0].sigma_m) == (900, 0.05)
    stamps = [m.t for m in c.stream if isinstance(m, NavSample | RangeMeasurement)]
    assert stamps == sorted(stamps)
    assert np.isnan(c.crlb).all()  # no bound claimed for these logs


@pytest.mark.xfail(
    strict=True,
    reason="open in issue 12: at the merged main the mean NEES is 0.51 (helper A's branch alone: 5.97; the "
    "straight run's branch decisions move with last-digit changes), but 1 of 180 estimates (t = 1450 s, 0.99 m "
    "off) says 'ok' where no range on a straight run can settle the mirror. The fixed-lag window's marginals "
    "can claim a 10 m sigma along the range ring for a 35 m error; the floor (BranchGuard.unsettled) holds while "
    "the ranges' lines of sight at the solution's own history read as unsettled",
)
def test_the_fixed_lag_graph_is_honest_on_the_straight_run() -> None:
    """Issue 12: the straight run's ring of placements is flagged and covered by the onboard fixed-lag graph."""
    c = foreign_bench.case("straight-run")
    estimates = run_estimator(registry.make_estimator("fg-fixed-lag", PAIR), c)
    values = np.array([nees(e, t) for e, t in zip(estimates, c.truth, strict=True)])
    # A chi-square(2) mean is 2; the ring's covariance is wider than a Gaussian's (it spans the arc).
    assert float(np.mean(values)) < 2.0
    assert all(e.status != "ok" for e in estimates)  # nothing on this geometry is settled

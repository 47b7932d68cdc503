"""The study model against a literal port of the MATLAB, and its invariants."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import fraction_tolerance

from coopnav.correction import TestPointLayout
from coopnav.frames import FloatArray
from sim.study.config import StudyConfig
from sim.study.model import lv_track, measure_ranges, run_rounds
from sim.study.sweeps import run_study


def _matlab_lv(cfg: StudyConfig, bias_deg: float, forced: FloatArray) -> tuple[list[FloatArray], list[FloatArray]]:
    """calculateLVTrack, loop for loop (x = north, y = east)."""
    h = math.radians(cfg.heading_deg)
    eh = math.radians(cfg.heading_deg + bias_deg)
    v, d = cfg.speed_mps, cfg.delay_s
    taus = cfg.transit_times_s()
    s = np.array([v * cfg.dr_time_s * math.cos(h), v * cfg.dr_time_s * math.sin(h)])
    ints = [s + d * v * np.array([math.cos(h), math.sin(h)])]
    t = forced + np.array([v * cfg.dr_time_s * math.cos(eh), v * cfg.dr_time_s * math.sin(eh)])
    trues = [t + d * v * np.array([math.cos(eh), math.sin(eh)])]
    for k in range(1, len(cfg.test_points.points)):
        s = ints[-1] + v * taus[k - 1] * np.array([math.cos(h), math.sin(h)])
        ints.append(s + d * v * np.array([math.cos(h), math.sin(h)]))
        t = trues[-1] + v * taus[k - 1] * np.array([math.cos(eh), math.sin(eh)])
        trues.append(t + d * v * np.array([math.cos(eh), math.sin(eh)]))
    return ints, trues


def _matlab_fv(cfg: StudyConfig, bias_deg: float, lv_starts: FloatArray, lv_ends: FloatArray) -> FloatArray:
    """calculateFVTrack's true end positions: each intended leg rotated by the bias."""
    h = math.radians(cfg.heading_deg)
    err = math.radians(bias_deg)
    tps = cfg.test_points.horizontal
    rot = np.column_stack(
        [
            tps[:, 0] * math.cos(h) - tps[:, 1] * math.sin(h),
            tps[:, 0] * math.sin(h) + tps[:, 1] * math.cos(h),
        ]
    )
    intended, true = np.zeros(2), np.zeros(2)
    ends = []
    for k in range(len(tps)):
        for target in (lv_starts[k] + rot[k], lv_ends[k] + rot[k]):
            leg = target - intended
            angle, dist = math.atan2(leg[1], leg[0]) + err, math.hypot(*leg)
            intended = target
            true = true + dist * np.array([math.cos(angle), math.sin(angle)])
        ends.append(true)
    return np.array(ends)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(
    heading=st.floats(-360, 360),
    lv_bias=st.floats(-10, 10),
    fv_bias=st.floats(-10, 10),
    delay=st.floats(0, 60),
    forced=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    three=st.booleans(),
)
def test_vectorised_model_equals_the_matlab_loops(
    heading: float,
    lv_bias: float,
    fv_bias: float,
    delay: float,
    forced: tuple[float, float],
    three: bool,
) -> None:
    pts = [(-200.0, 100.0), (-200.0, -100.0)] + ([(-100.0, 150.0)] if three else [])
    cfg = StudyConfig(
        heading_deg=heading, lv_bias_deg=lv_bias, fv_bias_deg=fv_bias, delay_s=delay, forced_error_m=forced,
        test_points=TestPointLayout.from_pairs(pts),
    )  # fmt: skip
    rnd = run_rounds(cfg, np.radians([lv_bias]), np.radians([fv_bias]), np.random.default_rng(0))[0]
    ints, trues = _matlab_lv(cfg, lv_bias, np.array(forced))
    np.testing.assert_allclose(rnd.lv_intended_end[0], np.array(ints), atol=1e-8)
    np.testing.assert_allclose(rnd.lv_true_end[0], np.array(trues), atol=1e-8)
    fv_true = _matlab_fv(cfg, fv_bias, rnd.lv_intended_start[0], rnd.lv_intended_end[0])
    np.testing.assert_allclose(rnd.fv_true_end[0], fv_true, atol=1e-8)


def test_lv_intended_track_follows_dr_time_transits_and_delays() -> None:
    cfg = StudyConfig(heading_deg=90.0, delay_s=10.0, transit_time_s=100.0)
    int_start, int_end, _, _ = lv_track(cfg, cfg.dr_time_s, np.zeros(1), np.zeros((1, 2)))
    # East at 1.5 m/s: TP1 starts after 1800 s, ends 10 s later; TP2 starts 100 s after that.
    np.testing.assert_allclose(int_start[0, :, 1], [2700.0, 2865.0], atol=1e-9)
    np.testing.assert_allclose(int_end[0, :, 1], [2715.0, 2880.0], atol=1e-9)
    np.testing.assert_allclose(int_end[0, :, 0], 0.0, atol=1e-9)


@pytest.mark.parametrize(
    "tps",
    [
        [(-200.0, 100.0), (-200.0, -100.0)],
        [(-200.0, 100.0), (-200.0, -100.0), (-100.0, 150.0, 5.0)],
    ],
)
def test_a_forced_error_without_drift_is_removed_exactly(tps: list[tuple[float, ...]]) -> None:
    layout = TestPointLayout.from_pairs([p if len(p) == 3 else (*p, 0.0) for p in tps])
    cfg = StudyConfig(lv_bias_deg=0.0, fv_bias_deg=0.0, forced_error_m=(12.0, -30.0), test_points=layout)
    rnd = run_study(cfg).rounds[0]
    assert rnd.pre_error_m[0] == pytest.approx(math.hypot(12.0, 30.0), abs=1e-9)
    np.testing.assert_allclose(rnd.correction[0], [12.0, -30.0], atol=1e-9)
    assert rnd.residual_m[0] < 1e-9


@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(heading=st.floats(-360, 360), seed=st.integers(0, 2**16))
def test_rotating_the_whole_scenario_leaves_the_residuals_unchanged(heading: float, seed: int) -> None:
    base = StudyConfig(p_spurious=0.4, max_spurious_m=20.0, delay_s=5.0, seed=seed)
    ref = run_study(base)
    rot = run_study(dataclasses.replace(base, heading_deg=heading))
    for a, b in zip(ref.rounds, rot.rounds, strict=True):
        np.testing.assert_allclose(b.residual_m, a.residual_m, atol=1e-7)
        np.testing.assert_allclose(b.pre_error_m, a.pre_error_m, atol=1e-7)


def test_the_matlab_sign_reduces_the_single_run_error_and_the_printed_sign_does_not() -> None:
    cfg = StudyConfig(lv_bias_deg=-3.0, fv_bias_deg=3.0, heading_deg=90.0)
    rnd = run_study(cfg).rounds[0]
    assert rnd.residual_m[0] < 0.2 * rnd.pre_error_m[0]
    printed = rnd.relative_error + rnd.correction  # Eq. 23 as printed: the correction negated
    assert float(np.hypot(*printed[0])) > 1.8 * rnd.pre_error_m[0]
    assert rnd.pre_error_m[0] == pytest.approx(294.3166591, abs=1e-6)
    assert rnd.residual_m[0] == pytest.approx(42.3516376, abs=1e-6)


def test_spurious_ranges_have_the_configured_probability_and_bounds() -> None:
    cfg = StudyConfig(p_spurious=0.4, max_spurious_m=20.0)
    zeros = np.zeros((50_000, 2, 2))
    far = zeros + np.array([0.0, 500.0])
    _, errors = measure_ranges(cfg, zeros, far, np.random.default_rng(1))
    hit = errors != 0.0
    # Fractions of Bernoulli draws within Z_MONTE_CARLO standard errors (``tolerances``).
    assert hit.mean() == pytest.approx(0.4, abs=fraction_tolerance(0.4, hit.size))
    assert np.abs(errors).max() <= 20.0
    assert (errors[hit] > 0).mean() == pytest.approx(0.5, abs=fraction_tolerance(0.5, int(hit.sum())))
    _, none = measure_ranges(dataclasses.replace(cfg, p_spurious=0.0), zeros, far, np.random.default_rng(1))
    assert not none.any()


def test_negative_spurious_ranges_are_clamped_and_counted(caplog: pytest.LogCaptureFixture) -> None:
    cfg = StudyConfig(p_spurious=1.0, max_spurious_m=1000.0)
    lv = np.zeros((200, 2, 2))
    ranges, _ = measure_ranges(cfg, lv, lv + np.array([0.0, 1.0]), np.random.default_rng(3))
    assert ranges.min() == 0.0
    assert "clamped to 0 m" in caplog.text


def test_repeated_corrections_carry_the_error_by_the_chosen_model() -> None:
    cfg = StudyConfig(lv_bias_deg=0.0, fv_bias_deg=0.0, forced_error_m=(10.0, -5.0), corrections=3)
    matlab = run_study(cfg).rounds
    assert len(matlab) == 3
    # The MATLAB restarts the LV at -residual, which is zero here: nothing left to correct.
    assert [float(r.pre_error_m[0]) for r in matlab] == pytest.approx([math.hypot(10, 5), 0.0, 0.0], abs=1e-9)
    continuous = run_study(dataclasses.replace(cfg, repeat_model="continuous")).rounds
    assert [float(r.pre_error_m[0]) for r in continuous] == pytest.approx([math.hypot(10, 5)] * 3, abs=1e-9)
    assert max(float(r.residual_m[0]) for r in continuous) < 1e-9


def test_same_seed_same_numbers_and_different_seed_different_numbers() -> None:
    cfg = StudyConfig(p_spurious=0.4, max_spurious_m=10.0, iterations=3, seed=7)
    a, b = run_study(cfg), run_study(cfg)
    np.testing.assert_array_equal(a.rounds[0].residual_m, b.rounds[0].residual_m)
    c = run_study(dataclasses.replace(cfg, seed=8))
    assert not np.array_equal(a.rounds[0].residual_m, c.rounds[0].residual_m)

"""Tests for coopnav.pipeline.replay: noiseless recovery of a known DR offset, truth, errors, progress.

The stream is built here by hand: the LV runs east at 1.5 m/s; the FV starts
beneath it (10 m deeper) and circles behind it. The FV's DR is its truth; the
LV's DR is its truth shifted by a constant ``(3, -4)`` m. Ranges are exact and
report a 0.1 m sigma.

The two vehicles start at the same horizontal position on purpose. Ranges see
the relative track only up to a common rotation (the gauge); away from the
origin the graph's priors (1 m on the initial offset, 3 deg on each compass)
would rather rotate the relative track than pay for a 5 m offset. With the
true relative position zero at the start, a rotation buys no smaller offset,
so the offset is what the ranges alone say.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from coopnav.errors import ConfigError, CoopnavError
from coopnav.estimators import registry
from coopnav.estimators.parts import InitConfig
from coopnav.estimators.protocol import Pair
from coopnav.eval import Truth
from coopnav.frames import FloatArray
from coopnav.io.log import record_time
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement
from coopnav.pipeline.replay import LogResult, replay_log

DURATION_S = 600
RANGE_EVERY_S = 10
LV_DR_OFFSET = (3.0, -4.0)  # LV DR minus LV truth
LV_DEPTH, FV_DEPTH = 10.0, 20.0
CIRCLE_RADIUS = 40.0
CIRCLE_PERIOD_S = 300.0
SIGMA_M = 0.1
PAIR = Pair()
#: c = (LV true - LV DR) - (FV true - FV DR) = -(3, -4) - 0.
C_TRUE = np.array([-LV_DR_OFFSET[0], -LV_DR_OFFSET[1]])
N_RANGES = DURATION_S // RANGE_EVERY_S
SCORE_KEYS = {"rmse_m", "median_m", "max_m", "final_m", "track_rmse_m", "track_max_m"}
COUNT_KEYS = {"estimator", "ranges_used", "estimates", "corrections", "wall_s"}


def true_paths() -> tuple[FloatArray, FloatArray, FloatArray]:
    """Times and the true (north, east) of the LV and the FV at every whole second."""
    t = np.arange(DURATION_S + 1, dtype=np.float64)
    w = 2.0 * math.pi / CIRCLE_PERIOD_S
    lv = np.stack([np.zeros_like(t), 1.5 * t], axis=-1)
    fv = lv + CIRCLE_RADIUS * np.stack([np.cos(w * t) - 1.0, np.sin(w * t)], axis=-1)
    return t, lv, fv


def build_stream(*, truth: bool = True, ranges: bool = True, fv_name: str = "fv", lv_name: str = "lv") -> list[Message]:
    """The 1 Hz stream: truth (optional), both DRs, and an exact range every 10 s."""
    t, lv, fv = true_paths()
    out: list[Message] = []
    for i, ti in enumerate(t):
        if truth:
            out.append(GroundTruth(ti, lv_name, lv[i, 0], lv[i, 1], LV_DEPTH, math.pi / 2))
            out.append(GroundTruth(ti, fv_name, fv[i, 0], fv[i, 1], FV_DEPTH, 0.0))
        out.append(NavSample(ti, lv_name, lv[i, 0] + LV_DR_OFFSET[0], lv[i, 1] + LV_DR_OFFSET[1], LV_DEPTH,
                             math.pi / 2, 1.5))  # fmt: skip
        out.append(NavSample(ti, fv_name, fv[i, 0], fv[i, 1], FV_DEPTH, 0.0, 1.5))
        if ranges and i % RANGE_EVERY_S == 0 and i > 0:
            slant = math.hypot(fv[i, 0] - lv[i, 0], fv[i, 1] - lv[i, 1], FV_DEPTH - LV_DEPTH)
            out.append(RangeMeasurement(ti, fv_name, lv_name, slant, SIGMA_M))
    return out


STREAM = build_stream()
_RESULTS: dict[str, LogResult] = {}


def result(name: str) -> LogResult:
    """Smooth the stream with one estimator (once per test session)."""
    if name not in _RESULTS:
        # The estimators' own solutions on an exact log, with the configured noise (calibrated: see
        # test_calibrated_fg_batch_on_the_exact_log_keeps_the_offset_with_a_small_nonzero_covariance).
        _RESULTS[name] = replay_log(STREAM, name, PAIR, calibrate="off")
    return _RESULTS[name]


def offsets(r: LogResult) -> FloatArray:
    return np.array([(e.offset_north, e.offset_east) for e in r.estimates])


def errors(r: LogResult) -> FloatArray:
    return np.asarray(np.hypot(*(offsets(r) - C_TRUE).T))


# --- the truth -------------------------------------------------------------------------------------


def test_true_correction_is_the_dr_offset_exactly() -> None:
    times = np.arange(0.0, DURATION_S + 1.0, 7.5)  # between samples too
    c = Truth.from_records(STREAM).correction(PAIR.lv, PAIR.fv, times)
    assert c is not None
    assert c.inside.all()
    # Every value is a multiple of 0.5 m or cancels exactly, so the difference is exact.
    np.testing.assert_array_equal(c.values, np.tile(C_TRUE, (times.size, 1)))


def test_true_relative_is_lv_minus_fv_truth() -> None:
    t, lv, fv = true_paths()
    rel = Truth.from_records(STREAM).relative(PAIR.lv, PAIR.fv, t[::5])
    assert rel is not None
    assert rel.values.shape == (t[::5].size, 2)
    np.testing.assert_allclose(rel.values, (lv - fv)[::5], atol=1e-12)


def test_without_ground_truth_there_is_no_truth_and_no_score() -> None:
    stream = build_stream(truth=False)
    times = np.array([10.0, 20.0])
    truth = Truth.from_records(stream)
    assert truth.correction(PAIR.lv, PAIR.fv, times) is None
    assert truth.relative(PAIR.lv, PAIR.fv, times) is None
    r = replay_log(stream, "closed-form", PAIR)
    assert r.correction is None
    assert r.relative is None
    assert set(r.summary()) == COUNT_KEYS


def test_truth_of_one_vehicle_only_is_no_truth() -> None:
    truth = Truth.from_records([m for m in STREAM if not (isinstance(m, GroundTruth) and m.vehicle == "fv")])
    assert truth.correction(PAIR.lv, PAIR.fv, np.array([10.0])) is None
    assert truth.relative(PAIR.lv, PAIR.fv, np.array([10.0])) is None


def test_true_correction_needs_both_vehicles_dr() -> None:
    truth = Truth.from_records([m for m in STREAM if not (isinstance(m, NavSample) and m.vehicle == "lv")])
    assert truth.correction(PAIR.lv, PAIR.fv, np.array([10.0])) is None
    assert truth.relative(PAIR.lv, PAIR.fv, np.array([10.0])) is not None  # truth alone suffices


def test_samples_after_the_truth_ends_are_not_scored_and_are_counted() -> None:
    """The LV's truth stops at 400 s: estimates and track samples after it are left out, not held."""
    stream = [m for m in STREAM if not (isinstance(m, GroundTruth) and m.vehicle == "lv" and m.t > 400.0)]
    r = replay_log(stream, "closed-form", PAIR)
    assert r.correction is not None
    assert r.relative is not None
    # Ranges every 10 s from 10 s: 40 inside [0, 400] s, 20 after. Track samples: 401 inside, 200 after.
    assert (r.correction.scored.sum(), r.correction.unscored) == (40, 20)
    assert (r.relative.scored.sum(), r.relative.unscored) == (401, 200)
    assert r.correction.t[-1] == 400.0
    full = result("closed-form")
    assert full.correction is not None
    assert full.correction.stats is not None
    np.testing.assert_array_equal(r.correction.errors, full.correction.errors[:40])
    summary = r.summary()
    assert (summary["unscored_estimates"], summary["unscored_track"]) == (20, 200)
    assert summary["final_m"] == pytest.approx(float(full.correction.errors[39]), abs=1e-12)
    assert "unscored_estimates" not in full.summary()


# --- every estimator on the noiseless stream -------------------------------------------------------


@pytest.mark.parametrize("name", registry.names())
def test_every_estimator_gives_one_estimate_per_range_and_scores(name: str) -> None:
    r = result(name)
    assert r.estimator == name
    assert r.pair == PAIR
    assert len(r.estimates) == N_RANGES
    assert [e.t for e in r.estimates] == [float(RANGE_EVERY_S * k) for k in range(1, N_RANGES + 1)]
    assert np.isfinite(np.array([e.covariance for e in r.estimates])).all()
    assert r.correction is not None
    assert r.correction.unscored == 0
    np.testing.assert_array_equal(r.correction.truth, np.tile(C_TRUE, (N_RANGES, 1)))
    # The tracks: every FV DR sample of the log (the last range is at its end here), the FV's DR being the frame.
    _, lv, fv = true_paths()
    assert len(r.lv_track) == len(r.fv_track) == DURATION_S + 1
    np.testing.assert_array_equal(r.lv_track.t, np.arange(DURATION_S + 1.0))
    np.testing.assert_array_equal(r.fv_track.positions, fv)
    summary = r.summary()
    assert set(summary) == COUNT_KEYS | SCORE_KEYS
    assert summary["estimator"] == name
    assert summary["estimates"] == N_RANGES
    errs = r.correction.errors
    np.testing.assert_allclose(errs, errors(r), atol=1e-12)
    assert summary["rmse_m"] == pytest.approx(float(np.sqrt(np.mean(errs**2))))
    assert summary["median_m"] == pytest.approx(float(np.median(errs)))
    assert summary["max_m"] == pytest.approx(float(errs.max()))
    assert summary["final_m"] == pytest.approx(float(errs[-1]))
    track = np.hypot(*((r.lv_track.positions - r.fv_track.positions) - (lv - fv)).T)
    assert summary["track_rmse_m"] == pytest.approx(float(np.sqrt(np.mean(track**2))))
    assert summary["track_max_m"] == pytest.approx(float(track.max()))


def test_fg_batch_recovers_the_offset() -> None:
    r = result("fg-batch")
    err = errors(r)
    assert r.ranges_used == N_RANGES
    assert err.max() < 0.2, err.max()  # measured 0.116 m, at the first range (sigma 0.43 m there)
    assert float(np.median(err)) < 0.03  # measured 17 mm
    assert err[-1] < 1e-4  # measured 1.6 um
    # Smoothed: the LV's track in the FV's frame (here the true frame) is its truth, between ranges too.
    _, lv, _ = true_paths()
    track = np.hypot(*(r.lv_track.positions - lv).T)
    assert float(np.sqrt(np.mean(track**2))) < 0.05  # measured 31 mm
    assert track.max() < 0.2  # measured 0.116 m
    # Each estimate's covariance covers its error (within 3 sigma of the larger axis).
    for e, d in zip(r.estimates, err, strict=True):
        assert d < 3.0 * math.sqrt(max(np.linalg.eigvalsh(np.reshape(e.covariance, (2, 2))))), e


def test_calibrated_fg_batch_on_the_exact_log_keeps_the_offset_with_a_small_nonzero_covariance() -> None:
    r = replay_log(STREAM, "fg-batch", PAIR, calibrate="auto")
    assert r.calibration is not None
    assert r.calibration.converged
    err = errors(r)
    assert err.max() < 1e-3  # measured 33 nm: exact ranges and DR, whatever the sigmas
    # The sigmas end at their bounds (a hundredth of the stated ones), not at zero: every
    # estimate keeps a covariance, at least the bounded range sigma over sqrt(ranges).
    floor = SIGMA_M / 100.0 / math.sqrt(N_RANGES)
    for e, d in zip(r.estimates, err, strict=True):
        sd = math.sqrt(max(np.linalg.eigvalsh(np.reshape(e.covariance, (2, 2)))))
        assert floor < sd
        assert d < 3.0 * sd


def test_closed_form_is_exact_once_it_has_a_baseline() -> None:
    r = result("closed-form")
    err = errors(r)
    assert r.ranges_used == N_RANGES
    # Until the TPs are 50 m apart: no correction (zero), i.e. the whole 5 m offset.
    first = int(np.argmax(err < 1e-9))
    assert first == 7  # measured: the 8th range (t = 80 s)
    np.testing.assert_array_equal(offsets(r)[:first], np.zeros((first, 2)))
    # Those first 7 are the prior's zero, no correction; the summary counts the rest.
    assert [e.status for e in r.estimates[: first + 1]] == ["prior"] * first + ["ok"]
    assert (r.corrections, r.reason, r.summary()["corrections"]) == (N_RANGES - first, None, N_RANGES - first)
    assert err[first:].max() < 1e-9  # measured 1e-13 m: exact ranges give the exact answer


@pytest.mark.parametrize("name", ["fg-isam2", "fg-fixed-lag"])
def test_incremental_graphs_converge_to_the_offset(name: str) -> None:
    r = result(name)
    err = errors(r)
    assert r.ranges_used == N_RANGES
    # The delayed start: until its ranges are in and settle the placement (placement_gate: with
    # 0.1 m ranges and the 100 m unknown-offset prior, the 17th, at t = 170 s) the solver waits.
    # Before min_ranges the estimate is the prior's, no correction; from it the held ranges' best
    # placement (graph.held), "ambiguous" since they have not settled it.
    init = InitConfig()
    first = next(i for i, e in enumerate(r.estimates) if e.status != "prior")
    placed = next(i for i, e in enumerate(r.estimates) if e.status not in ("prior", "ambiguous"))
    assert first == init.min_ranges - 1
    assert placed == 16 < init.window_ranges
    assert [e.status for e in r.estimates[first:placed]] == ["ambiguous"] * (placed - first)
    np.testing.assert_allclose(err[:first], np.linalg.norm(C_TRUE))
    assert err[first:].max() < 0.5
    assert float(np.median(err)) < 0.05  # measured 27 mm
    assert err[-1] < 1e-4  # measured 19 um


def test_drift_ekf_finds_the_constant_offset() -> None:
    """The EKF's state carries the unknown offset at the DR origins and starts from the placement search.

    Before: its state assumed the DR origins true, and its gate rejected 56 of the 60 ranges.
    """
    r = result("ekf")
    assert r.ranges_used == N_RANGES
    assert r.summary()["ranges_used"] == N_RANGES
    assert len(r.estimates) == N_RANGES  # an estimate at every range handed to it
    assert errors(r)[-1] < 0.5  # a 0.1 m sigma; the gauge is the compass prior's


def test_filtered_corrections_are_held_between_ranges() -> None:
    r = result("fg-isam2")
    t, lv, _ = true_paths()
    lv_dr = lv + np.array(LV_DR_OFFSET)
    applied = r.lv_track.positions - lv_dr  # the correction the track used at each second
    np.testing.assert_allclose(applied[:RANGE_EVERY_S], 0.0, atol=1e-12)  # nothing before the first range
    est = offsets(r)
    for k in range(N_RANGES):
        held = slice(RANGE_EVERY_S * (k + 1), RANGE_EVERY_S * (k + 2))
        np.testing.assert_allclose(applied[held], np.tile(est[k], (len(t[held]), 1)), atol=1e-9)


def test_smoothed_corrections_are_interpolated_between_ranges() -> None:
    r = result("fg-batch")
    t, lv, _ = true_paths()
    applied = r.lv_track.positions - (lv + np.array(LV_DR_OFFSET))
    est, times = offsets(r), np.array([e.t for e in r.estimates])
    for k in range(2):
        np.testing.assert_allclose(applied[:, k], np.interp(t, times, est[:, k]), atol=1e-9)


# --- errors ----------------------------------------------------------------------------------------


def test_no_range_between_the_pair_names_the_vehicles() -> None:
    with pytest.raises(CoopnavError, match=r"no usable range between 'fv' and 'lv' in the log.*--fv, --lv"):
        replay_log(build_stream(ranges=False), "fg-batch", PAIR)
    stream = build_stream(fv_name="auv2", lv_name="auv1")
    with pytest.raises(CoopnavError, match=r"between 'ghost' and 'auv1'"):
        replay_log(stream, "ekf", Pair(fv="ghost", lv="auv1"))


def test_a_named_pair_other_than_fv_and_lv_works() -> None:
    r = replay_log(build_stream(fv_name="auv2", lv_name="auv1"), "closed-form", Pair(fv="auv2", lv="auv1"))
    assert len(r.estimates) == N_RANGES
    np.testing.assert_allclose(offsets(r)[-1], C_TRUE, atol=1e-9)


def test_unknown_estimator_lists_the_choices() -> None:
    with pytest.raises(ConfigError, match=r"estimator 'kalman' is unknown; choose from closed-form, ekf, fg-batch, "
                                          r"fg-isam2, fg-fixed-lag"):  # fmt: skip
        replay_log(STREAM, "kalman", PAIR)


# --- progress --------------------------------------------------------------------------------------


def test_progress_counts_increase_and_stay_within_the_log() -> None:
    calls: list[int] = []
    replay_log(STREAM, "closed-form", PAIR, progress=calls.append)
    n = len(STREAM)
    assert n == 2464
    assert len(calls) >= 100  # about every 1 %
    assert all(b > a for a, b in itertools.pairwise(calls))
    assert calls[0] > 0
    assert calls[-1] <= n
    assert n - calls[-1] < n // 100  # the last within one step of the end


def test_progress_on_a_short_log_reaches_every_record() -> None:
    stream = [m for m in STREAM if record_time(m) <= 20.0]
    calls: list[int] = []
    replay_log(stream, "fg-batch", PAIR, progress=calls.append)
    assert calls == list(range(1, len(stream) + 1))

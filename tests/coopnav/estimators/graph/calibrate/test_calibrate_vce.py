"""Tests for coopnav.estimators.graph.calibrate.vce: the loop on known-noise logs."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from calibration_logs import PAIR, STATED, log, solved, solved_core
from tolerances import solver_tolerance

from coopnav.errors import EstimatorError
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph import calibrate as cal
from coopnav.estimators.graph import pair as pair_module
from coopnav.estimators.graph.calibrate import pooling
from coopnav.estimators.graph.pair import PairGraph, calibrate_log
from coopnav.estimators.graph.polish import LM_TOL
from coopnav.estimators.parts import RobustKernel, SolverConfig
from coopnav.messages import RangeMeasurement


def test_ranges_ten_times_noisier_than_stated_are_calibrated_within_four_standard_errors() -> None:
    true_sigma = 10 * STATED
    got = calibrate_log(log(true_sigma, along=0.002), GraphConfig(pair=PAIR))
    est = got.estimates["range_sigma.fv~lv"]
    assert est.calibrated
    assert est.pool == "range.fv~lv"
    assert abs(est.value - true_sigma) <= 4.0 * est.sigma
    assert got.config.range_sigma_by_link["fv~lv"] == est.value
    assert got.config.calibrate == "off"
    assert got.converged


def test_odometry_ten_times_noisier_than_the_default_is_calibrated_through_its_pool() -> None:
    # Along-track DR error 2 % per metre, ten times the default; no cross-track or heading error.
    got = calibrate_log(log(0.05, along=0.02), GraphConfig(pair=PAIR))
    along = {v: got.estimates[f"odometry.{v}.along"] for v in ("lv", "fv")}
    for est in along.values():
        # Whichever pool carried it: calibrated. A pool mixes its members' true factors
        # (along: 100, the defaults' 0.2 % to 2 %; cross track and heading: 0), so its factor
        # lies between them; the defaults (factor 1, standard error sqrt(2 / r) there) are
        # rejected by four standard errors.
        se = math.sqrt(2.0 / est.redundancy)
        assert est.calibrated
        assert est.redundancy >= pooling.MIN_REDUNDANCY
        assert 1.0 + 4.0 * se < est.factor < 100.0 * (1.0 + 4.0 * se)


def test_an_exact_log_keeps_its_answer_with_an_honest_covariance_at_the_bounds() -> None:
    msgs = log(0.0)
    cfg = GraphConfig(pair=PAIR, robust=RobustKernel("none"))
    got = calibrate_log(msgs, cfg)
    est = got.estimates["range_sigma.fv~lv"]
    # Residuals of rounding and the 1 ms stamp only: the range sigma ends at its bound, 100 times
    # below the stated 0.5 m, not at zero.
    assert est.bounded
    assert est.value == pytest.approx(STATED / math.sqrt(pooling.MAX_CHANGE))
    plain = solved(msgs, dataclasses.replace(cfg, calibrate="off"))
    for t in (100.0, 300.0, 600.0):
        a, b = got.graph.estimate(t), plain.estimate(t)
        # The same answer as uncalibrated (both exact to well under the 5 mm sigma) ...
        assert np.hypot(*(np.array(a.offset) - np.array(b.offset))) < 5e-3
        # ... with a covariance that is small but not zero: at least the bounded range sigma
        # over the square root of the ranges in the log.
        sd = math.sqrt(max(np.linalg.eigvalsh(np.array(a.cov).reshape(2, 2))))
        assert sd > est.value / math.sqrt(len(got.graph.branches.samples))


def test_the_calibrated_config_reproduces_the_calibrated_solution() -> None:
    msgs = log(2.0, along=0.004, scale_lv=0.03)
    got = calibrate_log(msgs, GraphConfig(pair=PAIR))
    again = solved(msgs, got.config)
    for t in (150.0, 450.0):
        a, b = got.graph.estimate(t), again.estimate(t)
        sd = math.sqrt(max(np.linalg.eigvalsh(np.array(a.cov).reshape(2, 2))))
        # One branch, one minimum: the rebuilt graph lands within a hundredth of a sigma.
        assert np.hypot(*(np.array(a.offset) - np.array(b.offset))) < 0.01 * sd


def test_only_the_scales_move_when_noise_is_off() -> None:
    cfg = GraphConfig(pair=PAIR)
    got = calibrate_log(log(0.05, along=0.002, scale_lv=0.04), cfg, noise=False)
    assert got.config.odometry_by_vehicle == {}
    assert got.config.scale_of("lv") != 0.0


def test_calibration_needs_the_batch_mode_and_an_iteration() -> None:
    msgs = log(0.5)
    with pytest.raises(EstimatorError, match=r"solver\.mode='batch'"):
        cal.calibrate(solved_core(msgs, GraphConfig(pair=PAIR, solver=SolverConfig(mode="isam2"))))
    with pytest.raises(EstimatorError, match="max_iterations=0"):
        cal.calibrate(solved_core(msgs, GraphConfig(pair=PAIR)), max_iterations=0)


def test_a_log_without_ranges_is_left_as_it_is() -> None:
    msgs = [m for m in log(0.5) if type(m).__name__ != "RangeMeasurement"]
    got = calibrate_log(msgs, GraphConfig(pair=PAIR))
    assert (got.estimates, got.iterations, got.config.calibrate) == ({}, 0, "off")


def test_spurious_ranges_do_not_inflate_the_calibrated_range_sigma() -> None:
    """A fifth of the ranges 5-50 m long: the robust graph's MAD keeps the true 0.5 m within 30 %.

    The weighted square sum counts every spurious range as noise; with it the range sigma of
    a simulator log with 20 % spurious ranges climbed from 0.9 to 18 m and the graph became
    indeterminate.
    """
    msgs = log(STATED, along=0.002)
    rng = np.random.default_rng(11)
    spoiled = [
        dataclasses.replace(m, range_m=m.range_m + float(rng.uniform(5.0, 50.0)))
        if isinstance(m, RangeMeasurement) and rng.random() < 0.2
        else m
        for m in msgs
    ]
    got = calibrate_log(spoiled, GraphConfig(pair=PAIR))
    assert abs(got.estimates["range_sigma.fv~lv"].value - STATED) < 0.3 * STATED


def test_a_failed_calibration_falls_back_to_the_stated_noise(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """GTSAM's indeterminate system mid-calibration: a warning, and the stated noise's answer."""
    msgs = log(0.05, along=0.002)
    stated = solved(msgs, GraphConfig(pair=PAIR))
    calls = {"n": 0}

    def failing(*args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        cal.calibrate(*args, **kwargs)  # it re-noises the graph as it goes, then
        raise RuntimeError("\nIndeterminate linear system detected while working near variable 1")

    monkeypatch.setattr(pair_module, "calibrate", failing)
    graph = PairGraph(GraphConfig(pair=PAIR))
    for m in msgs:
        graph.add(m)
    with caplog.at_level("WARNING"):
        graph.finalize()
    assert calls["n"] == 1
    assert "calibration failed on this log (Indeterminate linear system" in caplog.text
    assert graph.calibration is None
    assert graph.config.calibrate == "off"
    # The stated noise's minimum, to its solver's stopping rule: two solutions of one graph, each
    # within sigma * sqrt(2 LM_TOL J) of it (``tolerances``; measured J and sigma, not assumed).
    est, core = graph.estimate(), graph.core
    sigma = math.sqrt(float(np.linalg.eigvalsh(est.cov).max()))
    cost, n = float(core.factors().error(core.solution())), int(core.factors().size())
    tol = solver_tolerance(sigma, cost, LM_TOL, LM_TOL, n_terms=n, solutions=2)
    np.testing.assert_allclose(est.offset, stated.estimate().offset, rtol=0.0, atol=tol)


def test_a_calibration_bug_is_not_taken_for_an_indeterminate_system(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any other ``RuntimeError`` mid-calibration is a bug: it reaches the caller, nothing falls back."""

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("some other GTSAM failure")

    monkeypatch.setattr(pair_module, "calibrate", broken)
    graph = PairGraph(GraphConfig(pair=PAIR))
    for m in log(0.05, along=0.002):
        graph.add(m)
    with pytest.raises(RuntimeError, match=r"^some other GTSAM failure$"):
        graph.finalize()

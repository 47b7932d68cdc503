"""Tests for coopnav.estimators.graph.calibrate: variance components and odometry scale on known-noise logs."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gtsam
import numpy as np
import pytest

from coopnav.errors import ConfigError, EstimatorError
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph import calibrate as cal
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.parts import RobustKernel, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.messages import Message, NavSample, RangeMeasurement

PAIR = Pair(fv="fv", lv="lv")
EVERY_S = 5
STATED = 0.5


def _log(range_sigma: float, along: float = 0.0, scale_lv: float = 0.0, seed: int = 3) -> list[Message]:
    """Ten minutes of two robots circling a yard; DR off by one along-track error per DR metre per
    range interval (the graph's model) and an LV scale error; ranges every 5 s, stated 0.5 m."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 601.0)
    lv = np.stack([20 * np.sin(t / 40), 20 * np.cos(t / 40)], -1)
    fv = np.stack([15 * np.cos(t / 55) + 50, 12 * np.sin(t / 35) - 4], -1)
    idx = np.arange(EVERY_S, t.size - 1, EVERY_S)
    msgs: list[Message] = []
    for name, x, s in (("lv", lv, scale_lv), ("fv", fv, 0.0)):
        v = np.diff(x, axis=0)
        course = np.arctan2(v[:, 1], v[:, 0])
        interval = np.searchsorted(idx, np.arange(v.shape[0]), side="right")
        e = along * rng.standard_normal(idx.size + 1)[interval]
        length = np.hypot(v[:, 0], v[:, 1]) * (1 + s)
        first = np.concatenate([[0], idx])[interval]
        err = np.stack([np.cos(course[first]), np.sin(course[first])], -1) * (e * length)[:, None]
        d = np.vstack([x[0], x[0] + np.cumsum((1 + s) * (v + err), axis=0)])
        heading = np.concatenate([course, course[-1:]])
        msgs += [NavSample(float(ti), name, float(p[0]), float(p[1]), 0.0, float(h), 1.0)
                 for ti, p, h in zip(t, d, heading, strict=True)]  # fmt: skip
    ranges = np.linalg.norm(lv[idx] - fv[idx], axis=-1) + range_sigma * rng.standard_normal(idx.size)
    stamps = t[idx] + 1e-3
    msgs += [RangeMeasurement(float(ti), "fv", "lv", float(r), STATED) for ti, r in zip(stamps, ranges, strict=True)]
    msgs.sort(key=lambda m: float(getattr(m, "t", 0.0)))
    return msgs


def _solved(msgs: list[Message], config: GraphConfig) -> PoseGraph:
    graph = PairGraph(config)
    for m in msgs:
        graph.add(m)
    graph.finalize()
    return cal.pair_core(graph)


def test_redundancies_lie_in_0_1_and_sum_to_m_minus_n() -> None:
    core = _solved(_log(0.5, along=0.002), GraphConfig(pair=PAIR))
    comps = cal.variance_components(core, core.solution())
    m, n = comps.redundancy.size, comps.unknowns
    assert comps.method == "exact"
    # trace(H) = n exactly; the Bayes tree's marginals are exact up to rounding.
    assert comps.redundancy.sum() == pytest.approx(m - n, abs=1e-6 * m)
    assert comps.redundancy.min() >= -1e-9
    assert comps.redundancy.max() <= 1 + 1e-9
    assert set(comps.groups) == {"range.fv~lv", *(f"odometry.{v}.{k}" for v in ("lv", "fv")
                                                   for k in ("along", "cross", "heading"))}  # fmt: skip


def test_hutchinson_probes_agree_with_the_exact_redundancies_within_their_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    core = _solved(_log(0.5, along=0.002), GraphConfig(pair=PAIR))
    exact = cal.variance_components(core, core.solution())
    monkeypatch.setattr(cal, "EXACT_MAX_FACTORS", 0)
    probed = cal.variance_components(core, core.solution(), seed=1)
    assert probed.method == "hutchinson"
    for name, rows in exact.groups.items():
        p = rows.size - exact.group_redundancy[name]
        # Per probe the group's sum has variance <= 2 p (hat_diagonal); at least FIRST_PROBES were run.
        bound = 4.0 * math.sqrt(2.0 * max(p, 1e-3) / cal.FIRST_PROBES)
        assert abs(probed.group_redundancy[name] - exact.group_redundancy[name]) <= bound


def test_an_exact_log_gives_zero_variance_factors() -> None:
    core = _solved(_log(0.0), GraphConfig(pair=PAIR, robust=RobustKernel("none")))
    comps = cal.variance_components(core, core.solution())
    # Exact DR and ranges, but each range is stamped 1 ms after the truth it measured: at under
    # 1 m/s that leaves at most 1 mm against the 0.5 m sigma, a factor of (1e-3 / 0.5)^2.
    assert max(comps.factors.values()) < (1e-3 / STATED) ** 2


def test_ranges_ten_times_noisier_than_stated_are_calibrated_within_four_standard_errors() -> None:
    true_sigma = 10 * STATED
    got = cal.calibrate_log(_log(true_sigma, along=0.002), GraphConfig(pair=PAIR))
    est = got.estimates["range_sigma.fv~lv"]
    assert est.calibrated
    assert abs(est.value - true_sigma) <= 4.0 * est.sigma
    assert got.config.range_sigma_by_link["fv~lv"] == est.value
    assert got.config.calibrate == "off"


def test_an_lv_odometry_scale_error_is_found_within_four_standard_errors() -> None:
    got = cal.calibrate_log(_log(0.05, along=0.002, scale_lv=0.04), GraphConfig(pair=PAIR))
    est = got.estimates["odometry_scale.lv"]
    assert abs(est.value - 0.04) <= 4.0 * est.sigma
    assert got.config.scale_of("lv") == est.value


def test_the_kernel_consistency_is_one_without_a_kernel_and_below_one_with_one() -> None:
    assert cal.kernel_consistency(RobustKernel("none")) == pytest.approx(1.0)
    cauchy = cal.kernel_consistency(RobustKernel("cauchy", 2.3849))
    huber = cal.kernel_consistency(RobustKernel("huber", 1.345))
    assert 0.5 < cauchy < 1.0
    assert 0.5 < huber < 1.0


def test_calibration_needs_the_batch_mode() -> None:
    with pytest.raises(EstimatorError, match=r"solver\.mode='batch'"):
        cal.calibrate(lambda c: _solved([], c), GraphConfig(pair=PAIR, solver=SolverConfig(mode="isam2")))


def test_the_config_refuses_bad_calibrated_values() -> None:
    with pytest.raises(ConfigError, match=r"range_sigma_by_link\['lv~fv'\]: name the link 'fv~lv'"):
        GraphConfig(range_sigma_by_link={"lv~fv": 1.0})
    with pytest.raises(ConfigError, match=r"odometry_scale\['lv'\]=0.9 is outside"):
        GraphConfig(odometry_scale={"lv": 0.9})
    with pytest.raises(ConfigError, match="calibrate='on'"):
        GraphConfig(calibrate="on")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="range_sigma_by_link"):
        GraphConfig(range_sigma_by_link={"fv~lv": -1.0})


def test_the_config_picks_each_vehicles_noise_scale_and_link_sigma() -> None:
    from coopnav.estimators.parts import OdometryNoise  # noqa: PLC0415

    noisy = OdometryNoise(0.02, 0.01, 10.0)
    cfg = GraphConfig(odometry_by_vehicle={"lv": noisy}, odometry_scale={"lv": 0.05},
                      range_sigma_by_link={"fv~lv": 0.1})  # fmt: skip
    assert (cfg.odometry_of("lv"), cfg.odometry_of("fv")) == (noisy, OdometryNoise())
    assert (cfg.scale_of("lv"), cfg.scale_of("fv")) == (0.05, 0.0)
    assert cfg.range_sigma(("lv", "fv"), 0.5) == 0.1
    assert cfg.range_sigma(("lv", "b1"), 0.5) == 0.5


def test_an_odometry_scale_divides_the_dr_increments() -> None:
    msgs = _log(0.0, scale_lv=0.0)
    plain = _solved(msgs, GraphConfig(pair=PAIR))
    scaled = _solved(msgs, dataclasses.replace(GraphConfig(pair=PAIR), odometry_scale={"lv": 0.25}))
    for core, factor in ((plain, 1.0), (scaled, 1.25)):
        f: Any = next(core.factors().at(i) for i in range(core.factors().size())
                      if isinstance(core.factors().at(i), gtsam.BetweenFactorPose2))  # fmt: skip
        chain = core.chains["lv"]
        dr = math.hypot(chain.dr[1].north - chain.dr[0].north, chain.dr[1].east - chain.dr[0].east)
        assert math.hypot(f.measured().x(), f.measured().y()) * factor == pytest.approx(dr)

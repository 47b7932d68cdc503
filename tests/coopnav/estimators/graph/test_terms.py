"""Tests for coopnav.estimators.graph.terms: factors made again from their terms."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gtsam
import numpy as np
import pytest
from tolerances import solver_tolerance

from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph.polish import tight_lm
from coopnav.estimators.graph.terms import OdometryTerm, RangeTerm, remade
from coopnav.estimators.parts import OdometryNoise, RangeModel
from coopnav.estimators.protocol import Pair
from coopnav.messages import Message, NavSample, RangeMeasurement

PAIR = Pair(fv="fv", lv="lv")


def _log() -> list[Message]:
    t = np.arange(0.0, 301.0)
    lv = np.stack([20 * np.sin(t / 40), 20 * np.cos(t / 40)], -1)
    fv = np.stack([15 * np.cos(t / 55) + 50, 12 * np.sin(t / 35) - 4], -1)
    msgs: list[Message] = []
    for name, x in (("lv", lv), ("fv", fv)):
        heading = np.arctan2(*np.diff(np.vstack([x, x[-1:] * 2 - x[-2:-1]]), axis=0).T[::-1])
        msgs += [NavSample(float(ti), name, float(p[0]) + 3.0, float(p[1]), 0.0, float(h), 1.0)
                 for ti, p, h in zip(t, x, heading, strict=True)]  # fmt: skip
    msgs += [RangeMeasurement(float(ti) + 1e-3, "fv", "lv", float(np.linalg.norm(lv[i] - fv[i])), 0.5)
             for i, ti in enumerate(t) if i % 5 == 0 and i > 0]  # fmt: skip
    msgs.sort(key=lambda m: float(getattr(m, "t", 0.0)))
    return msgs


def _graph(cfg: GraphConfig) -> PairGraph:
    graph = PairGraph(cfg)
    for m in _log():
        graph.add(m)
    graph.finalize()
    return graph


@pytest.mark.parametrize("ranges", [RangeModel(), RangeModel(bias=True, scale=True)], ids=["built-in", "custom"])
def test_remade_factors_under_another_config_are_those_a_build_with_it_makes(ranges: RangeModel) -> None:
    base = GraphConfig(pair=PAIR, ranges=ranges, calibrate="off")
    other = dataclasses.replace(base, odometry_by_vehicle={"lv": OdometryNoise(0.02, 0.01, 10.0)},
                                odometry_scale={"fv": -0.05}, range_sigma_by_link={"fv~lv": 0.1})  # fmt: skip
    first, built = _graph(base), _graph(other)
    kinds = {type(t) for t in first.core.terms}
    assert {OdometryTerm, RangeTerm} <= kinds
    again = remade(first.core.terms, other)
    values = built.core.solution()
    want = built.core.factors()
    assert again.size() == want.size()
    for i in range(want.size()):
        assert again.at(i).error(values) == pytest.approx(want.at(i).error(values), rel=1e-9, abs=1e-12)


def test_renoise_keeps_the_solution_a_warm_start_from_the_same_noise() -> None:
    cfg = GraphConfig(pair=PAIR, calibrate="off")
    graph = _graph(cfg)
    before = graph.estimate(200.0)
    graph.renoise(cfg)
    graph.finalize()
    after = graph.estimate(200.0)
    # Two polished solutions of one graph: within twice polish's rule on the correction's sigma
    # (``tolerances``); a renoise that changed any noise model would move it by centimetres.
    params = tight_lm()
    cost = float(graph.core.factors().error(graph.core.solution()))
    sigma = math.sqrt(float(np.linalg.eigvalsh(after.cov).max()))
    tol = solver_tolerance(sigma, cost, params.getRelativeErrorTol(), params.getAbsoluteErrorTol(),
                           n_terms=int(graph.core.factors().size()), solutions=2)  # fmt: skip
    assert after.offset == pytest.approx(before.offset, abs=tol), tol


def test_an_odometry_scale_divides_the_dr_increments() -> None:
    plain = _graph(GraphConfig(pair=PAIR, calibrate="off"))
    scaled = _graph(GraphConfig(pair=PAIR, odometry_scale={"lv": 0.25}, calibrate="off"))
    for graph, factor in ((plain, 1.0), (scaled, 1.25)):
        factors = graph.core.factors()
        f: Any = next(
            factors.at(i) for i in range(factors.size()) if isinstance(factors.at(i), gtsam.BetweenFactorPose2)
        )
        chain = graph.core.chains["lv"]
        dr = math.hypot(chain.dr[1].north - chain.dr[0].north, chain.dr[1].east - chain.dr[0].east)
        assert math.hypot(f.measured().x(), f.measured().y()) * factor == pytest.approx(dr)

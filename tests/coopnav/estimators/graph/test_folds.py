"""Tests for coopnav.estimators.graph.folds: custom ranges made built-in at held unknowns, same error."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from tolerances import float_tolerance

from coopnav.estimators.graph.factors import custom_range_factor, range_noise
from coopnav.estimators.graph.folds import folded_matching, folded_ranges, unknown_keys
from coopnav.estimators.graph.profile import UnknownRange
from coopnav.estimators.parts import RobustKernel

X0, X1 = gtsam.symbol("x", 0), gtsam.symbol("x", 1)
BEACON, SCALE, BIAS = gtsam.symbol("l", 0), gtsam.symbol("s", 0), gtsam.symbol("b", 0)
SIGMA_M = 0.5
ROBUST = RobustKernel()
#: (pose, other end, other is a pose, measured range, bias key, scale key); two share their keys.
RANGES = ((X0, BEACON, False, 10.0, None, SCALE), (X0, BEACON, False, 12.5, None, SCALE),
          (X1, BEACON, False, 11.0, None, SCALE), (X0, X1, True, 3.0, BIAS, SCALE))  # fmt: skip
#: Each factor's error is a handful of operations on ranges of ~10 m whitened by 0.5 m.
OPS_PER_FACTOR = 32


def values() -> gtsam.Values:
    v = gtsam.Values()
    v.insert(X0, gtsam.Pose2(0.0, 0.0, 0.3))
    v.insert(X1, gtsam.Pose2(2.0, 1.0, 0.5))
    v.insert(BEACON, np.array([8.0, 6.0]))
    v.insert(SCALE, 0.04)
    v.insert(BIAS, -0.7)
    return v


def graph_and_ranges() -> tuple[gtsam.NonlinearFactorGraph, list[UnknownRange]]:
    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.PriorFactorPose2(X0, gtsam.Pose2(), gtsam.noiseModel.Isotropic.Sigma(3, 1.0)))
    ranges = []
    for a, b, b_is_pose, z, bias, scale in RANGES:
        ranges.append(UnknownRange(graph.size(), (a, b), b_is_pose, z, SIGMA_M, ROBUST, bias, scale))
        graph.add(custom_range_factor(range_noise(SIGMA_M, ROBUST), a, b, b_is_pose, z, bias, scale))
    return graph, ranges


def _assert_same_factors(proxy: gtsam.NonlinearFactorGraph, graph: gtsam.NonlinearFactorGraph) -> None:
    at = values()
    assert proxy.size() == graph.size()
    for i in range(graph.size()):
        assert proxy.at(i).error(at) == pytest.approx(graph.at(i).error(at), abs=float_tolerance(1e3, OPS_PER_FACTOR))
    assert not any(isinstance(proxy.at(i), gtsam.CustomFactor) for i in range(proxy.size()))


def test_folded_by_index_keeps_every_factors_error() -> None:
    graph, ranges = graph_and_ranges()
    _assert_same_factors(folded_ranges(graph, values(), ranges), graph)


def test_folded_by_keys_matches_ranges_of_the_same_keys_in_their_order() -> None:
    graph, ranges = graph_and_ranges()
    assert unknown_keys(ranges[0]) == unknown_keys(ranges[1]) == (X0, BEACON, SCALE)
    assert unknown_keys(ranges[3]) == (X0, X1, BIAS, SCALE)  # the custom factor's own key order
    for i, u in enumerate(ranges):
        assert tuple(graph.at(u.index).keys()) == unknown_keys(u), i
    _assert_same_factors(folded_matching(graph, values(), ranges), graph)


def test_a_range_not_in_the_graph_any_more_is_skipped_and_no_ranges_is_the_graph_itself() -> None:
    graph, ranges = graph_and_ranges()
    gone = UnknownRange(99, (X1, BEACON), False, 4.0, SIGMA_M, ROBUST, None, SCALE)  # marginalised, say
    _assert_same_factors(folded_matching(graph, values(), [*ranges, gone]), graph)
    assert folded_matching(graph, values(), []) is graph

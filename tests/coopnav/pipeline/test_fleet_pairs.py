"""pipeline.fleet_pairs: a fleet's pair track is the pair view's, with the fleet graph's own tracks between ranges."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from tolerances import float_tolerance, solver_tolerance

from coopnav.estimators.graph import FleetGraph
from coopnav.estimators.graph.polish import LM_TOL
from coopnav.estimators.protocol import Pair
from coopnav.eval import Truth
from coopnav.frames import FloatArray
from coopnav.io.log import read_log
from coopnav.messages import Message, RangeMeasurement
from coopnav.pipeline.fleet import FleetResult, fleet_config, smooth_fleet
from coopnav.pipeline.replay import LogResult, replay_log

SAMPLE = Path(__file__).parents[3] / "datasets" / "sample-ftl" / "mission.bag"


@pytest.fixture(scope="module")
def records() -> tuple[Message, ...]:
    return read_log(SAMPLE).records


#: The pair view's batch (uncalibrated) holds the odometry scales; so does this fleet graph, to be the same graph.
HELD = dataclasses.replace(fleet_config(), scale_unknown="off")


@pytest.fixture(scope="module")
def fleet(records: tuple[Message, ...]) -> FleetResult:
    return smooth_fleet(records, HELD, pairs=True)


@pytest.fixture(scope="module")
def pair_view(records: tuple[Message, ...]) -> LogResult:
    return replay_log(records, "fg-batch", Pair(fv="fv", lv="lv"), calibrate="off")


def test_only_asked_pairs_are_made(records: tuple[Message, ...], fleet: FleetResult) -> None:
    assert smooth_fleet(records, fleet_config()).pairs == {}
    assert list(fleet.pairs) == ["fv~lv"]
    track = fleet.pairs["fv~lv"]
    assert (track.pair.fv, track.pair.lv) == ("fv", "lv")
    ranges = {r.t for r in records if isinstance(r, RangeMeasurement)}
    assert [e.t for e in track.estimates] == sorted(ranges)


def assert_covariances_close(got: FloatArray, want: FloatArray, rtol: float) -> None:
    """Each ``(2, 2)`` matrix within ``rtol`` of the other's size (an entry near zero moves as much as any)."""
    gap = np.abs(got - want).max(axis=(1, 2))
    size = np.abs(want).max(axis=(1, 2))
    assert np.all(gap <= rtol * size), float((gap / size).max())


@pytest.fixture(scope="module")
def bounds(records: tuple[Message, ...], pair_view: LogResult) -> tuple[float, float]:
    """How far two solves of one graph may leave a correction (m) and, relatively, its covariance.

    Each polished solve stops within ``sigma * sqrt(2 dJ)`` of the minimum under its rule
    (``tolerances.solver_tolerance``), with the cost and factor count of the graph itself. The
    covariance is one Jacobian of one joint marginal, linearised that far apart: to first order
    it moves relatively by twice the move over the sigma.
    """
    graph = FleetGraph(HELD)
    for r in records:
        graph.add(r)
    graph.flush()
    values = graph.solution()
    cost, n = float(graph.graph().error(values)), int(graph.graph().size())
    sigma = max(math.sqrt(float(np.linalg.eigvalsh(e.cov).max())) for e in pair_view.estimates)
    tol = solver_tolerance(sigma, cost, LM_TOL, LM_TOL, n_terms=n, solutions=2)
    return tol, 2.0 * tol / sigma


def test_the_corrections_are_the_pair_views_on_the_same_graph(
    fleet: FleetResult, pair_view: LogResult, bounds: tuple[float, float]
) -> None:
    """Two-vehicle fleet graph and pair graph (uncalibrated) are one graph."""
    tol, rtol = bounds
    ours, theirs = fleet.pairs["fv~lv"].estimates, pair_view.estimates
    assert [e.t for e in ours] == [e.t for e in theirs]
    for a, b in zip(ours, theirs, strict=True):
        assert math.hypot(a.offset_north - b.offset_north, a.offset_east - b.offset_east) <= tol, (a, b)
        assert_covariances_close(np.asarray([a.cov]), np.asarray([b.cov]), rtol)


def test_the_relative_track_is_the_fleet_tracks_difference(
    fleet: FleetResult, pair_view: LogResult, bounds: tuple[float, float]
) -> None:
    track = fleet.pairs["fv~lv"]
    np.testing.assert_array_equal(track.fv_track.t, pair_view.fv_track.t)
    np.testing.assert_array_equal(track.fv_track.positions, pair_view.fv_track.positions)
    between = fleet.trajectories["lv"].at(track.lv_track.t).positions - fleet.trajectories["fv"].positions
    scale = float(np.abs(track.fv_track.positions).max() + np.abs(between).max())
    got = track.lv_track.positions - track.fv_track.positions
    np.testing.assert_allclose(got, between, rtol=0.0, atol=float_tolerance(scale, 4))
    # Its covariance is the pair view's at every sample (interpolated between ranges, grown after the last).
    assert track.lv_track.covariance is not None
    assert pair_view.lv_track.covariance is not None
    # Entry by entry a convex mix of the estimates' plus the same growth: within their relative bound.
    assert_covariances_close(track.lv_track.covariance, pair_view.lv_track.covariance, bounds[1])


def test_the_pair_score_is_against_the_true_relative_position(records: tuple[Message, ...], fleet: FleetResult) -> None:
    track = fleet.pairs["fv~lv"]
    truth = Truth.from_records(records).relative("lv", "fv", track.lv_track.t)
    assert truth is not None
    assert track.relative is not None
    assert track.relative.stats is not None
    errors = np.hypot(*((track.lv_track.positions - track.fv_track.positions)[truth.inside] - truth.values).T)
    rounding = float_tolerance(1.0, 4 * len(errors))  # the squares' sum, in another order
    assert track.relative.stats.rmse == pytest.approx(float(np.sqrt(np.mean(errors**2))), rel=rounding)
    summary = track.summary()
    assert summary["track_rmse_m"] == track.relative.stats.rmse
    assert summary["track_max_m"] == float(errors.max())
    # The graph's tracks between ranges beat the pair view's interpolated correction here: under 1.2 m.
    assert track.relative.stats.rmse < 1.2

"""Tests for coopnav.estimators.graph.branches: the delayed start, branch re-checks and what estimates say.

The stream: the LV runs straight east at 1.5 m/s, the FV circles beside it
(40 m radius, 300 s period); the LV's DR is its truth shifted by an unknown
constant offset (a dive start), the FV's DR is exact, and every 10 s the FV
ranges the LV exactly. Before the global start the graphs ended 196-464 m off
on offsets of 50 and 112 m (issue 12), further than no correction at all.
"""

from __future__ import annotations

import math
from typing import Any

import gtsam
import numpy as np
import pytest

from coopnav.errors import EstimatorError
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph.branches import BranchGuard, rigid_fit
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.parts import InitConfig, Mode, SolverConfig
from coopnav.frames import FloatArray
from coopnav.messages import Message, NavSample, RangeMeasurement

SIGMA_M = 0.1
DURATION_S = 600
#: chi-square(2) at 0.999: an error this many "sigmas squared" out is a covariance that lies.
NEES_999 = -2.0 * math.log(1e-3)


def stream(offset: tuple[float, float], *, circling: bool = True, duration_s: int = DURATION_S) -> list[Message]:
    """The 1 Hz stream; ``circling=False`` flies the FV parallel to the LV (a straight run)."""
    t = np.arange(duration_s + 1, dtype=np.float64)
    w = 2.0 * math.pi / 300.0
    lv = np.stack([np.zeros_like(t), 1.5 * t], axis=-1)
    ring = np.stack([np.cos(w * t) - 1.0, np.sin(w * t)], axis=-1) if circling else np.zeros((t.size, 2))
    fv = lv + np.array([-60.0, -20.0]) + 40.0 * ring
    out: list[Message] = []
    for i, ti in enumerate(t.tolist()):
        out.append(NavSample(ti, "lv", lv[i, 0] + offset[0], lv[i, 1] + offset[1], 0.0, math.pi / 2, 1.5))
        out.append(NavSample(ti, "fv", fv[i, 0], fv[i, 1], 0.0, math.pi / 2, 1.5))
        if i and i % 10 == 0:
            out.append(RangeMeasurement(ti, "fv", "lv", float(np.hypot(*(fv[i] - lv[i]))), SIGMA_M))
    return out


def run(msgs: list[Message], mode: Mode = "batch", init: InitConfig | None = None) -> PairGraph:
    # Exact ranges: nothing to calibrate (every factor would go to its bound).
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode=mode), init=init or InitConfig(), calibrate="off"))
    for m in msgs:
        graph.add(m)
    graph.finalize()
    return graph


def nees(err: FloatArray, cov: FloatArray) -> float:
    return float(err @ np.linalg.solve(cov, err))


def polar(r: float, bearing_deg: float) -> tuple[float, float]:
    b = math.radians(bearing_deg)
    return (r * math.cos(b), r * math.sin(b))


def test_rigid_fit_recovers_a_move() -> None:
    move = gtsam.Pose2(12.0, -7.0, 2.5)
    src = np.random.default_rng(3).uniform(-100.0, 100.0, (20, 2))
    dst = np.array([move.transformFrom(p) for p in src])
    got = rigid_fit(src, dst)
    # Float rounding of 100 m coordinates, a few hundred operations deep.
    assert got.equals(move, 1e-9)


@pytest.mark.parametrize("bearing", [0.0, 135.0, 270.0])
@pytest.mark.parametrize("r", [5.0, 50.0, 200.0])
def test_batch_finds_any_initial_offset(r: float, bearing: float) -> None:
    offset = polar(r, bearing)
    graph = run(stream(offset))
    est = graph.estimate()
    err = est.offset + np.array(offset)  # the true correction is minus the LV's DR offset
    assert graph.ranges_used == DURATION_S // 10
    assert est.status == "ok"
    # Exact ranges: what error there is, is the offset prior's pull, and the covariance knows it.
    assert float(np.linalg.norm(err)) < 3.0 * math.sqrt(float(np.max(np.linalg.eigvalsh(est.cov))))
    assert nees(err, est.cov) < NEES_999


@pytest.mark.parametrize("mode", ["isam2", "fixed-lag"])
@pytest.mark.parametrize("bearing", [45.0, 225.0])
def test_incremental_modes_find_a_112_m_offset(mode: Mode, bearing: float) -> None:
    offset = polar(112.0, bearing)
    graph = run(stream(offset), mode)
    err = graph.estimate().offset + np.array(offset)
    assert float(np.linalg.norm(err)) < SIGMA_M


def test_the_start_waits_for_its_ranges() -> None:
    msgs = stream((30.0, -40.0))
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode="isam2")))
    seen, placed, held_nees = [], [], []
    for m in msgs:
        graph.add(m)
        if isinstance(m, RangeMeasurement):
            est = graph.estimate()
            seen.append(est.status)
            placed.append(graph.branches.placed)
            if not graph.branches.placed and est.status != "prior":
                held_nees.append(nees(est.offset + np.array((30.0, -40.0)), est.cov))
    init = InitConfig()
    # The start waits for min_ranges, and then until the ranges settle the placement
    # (placement_gate): here the 8th of the circling FV's ranges, well inside a window.
    placed_at = placed.index(True) + 1
    assert init.min_ranges < placed_at == 8 < init.window_ranges
    # Before min_ranges no correction; from it until the start, the held ranges' best placement,
    # "ambiguous" since they have not settled it (graph.held), its covariance covering the truth.
    assert seen[: init.min_ranges - 1] == ["prior"] * (init.min_ranges - 1)
    assert seen[init.min_ranges - 1 : placed_at - 1] == ["ambiguous"] * (placed_at - init.min_ranges)
    assert len(held_nees) == placed_at - init.min_ranges
    assert max(held_nees) < NEES_999
    assert "prior" not in seen[placed_at - 1 :]


def test_a_straight_run_is_flagged_and_covered() -> None:
    """Parallel straight tracks: one range value for the whole run, so a ring of placements fits."""
    offset = (25.0, 10.0)
    graph = run(stream(offset, circling=False))
    est = graph.estimate()
    err = est.offset + np.array(offset)
    assert est.status == "ambiguous"
    # The data cannot decide (the start waits for the whole window, which no range settles:
    # placement_gate), so the covariance spans the ring's placements...
    assert math.sqrt(float(np.linalg.eigvalsh(est.cov)[-1])) > 1.0
    assert nees(err, est.cov) < NEES_999  # ...and covers the truth


@pytest.mark.parametrize("mode", ["batch", "isam2"])
def test_a_wrong_branch_is_left(mode: Mode) -> None:
    """Put the solution on a wrong branch mid-run: the LV's chain shifted to the far side of the FV.

    The range then still fits, and the LV's headings are untouched, so only the later ranges
    (the FV circling) tell the branches apart.
    """
    msgs = stream((40.0, 30.0))
    half = len(msgs) // 2
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode=mode)))
    for m in msgs[:half]:
        graph.add(m)
    core = graph.core
    values = core.current_values()
    lv, fv = (values.atPose2(core.chains[v].keys[-1]) for v in ("lv", "fv"))
    across = gtsam.Pose2(-2.0 * (lv.x() - fv.x()), -2.0 * (lv.y() - fv.y()), 0.0)
    core.reseed(core.turned(values, "lv", across))
    for m in msgs[half:]:
        graph.add(m)
    graph.finalize()
    err = graph.estimate().offset + np.array((40.0, 30.0))
    assert graph.branches.switched >= 1
    assert float(np.linalg.norm(err)) < SIGMA_M


def test_fixed_lag_does_not_restart() -> None:
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode="fixed-lag")))
    for m in stream((50.0, 0.0)):
        graph.add(m)
    assert not graph.core.can_reseed
    with pytest.raises(EstimatorError, match="only batch and iSAM2"):
        graph.core.reseed(graph.core.current_values())


def test_bounded_history_checks_without_reseeding() -> None:
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode="isam2", keep_history=False)))
    for m in stream((50.0, 0.0)):
        graph.add(m)
    assert not graph.core.can_reseed
    err = graph.estimate().offset + np.array((50.0, 0.0))
    assert float(np.linalg.norm(err)) < SIGMA_M


def test_the_batch_checks_only_solved_states(monkeypatch: pytest.MonkeyPatch) -> None:
    """Between its checkpoints the batch's newest nodes are dead reckoning; no check may see them."""
    seen: list[bool] = []
    check = BranchGuard.check

    def spy(self: BranchGuard, core: PoseGraph, *args: Any, **kwargs: Any) -> gtsam.Values | None:
        seen.append(core.solver.settled)
        return check(self, core, *args, **kwargs)

    monkeypatch.setattr(BranchGuard, "check", spy)
    run(stream((50.0, 0.0)))
    assert len(seen) >= 2
    assert all(seen)


def test_a_range_before_any_lv_report_waits_without_error() -> None:
    # The ftl bench's fixed drift runs can lose the LV's first reports: the first ranges then
    # come before the LV's track, and the delayed start must not ask for the LV's DR origin
    # before the graph has one (a KeyError did end those flights).
    first_lv_t = 50.0
    graph = PairGraph(GraphConfig(solver=SolverConfig(mode="isam2")))
    for m in stream((30.0, -40.0)):
        if not (isinstance(m, NavSample) and m.vehicle == "lv" and m.t < first_lv_t):
            graph.add(m)
    assert graph.branches.placed
    # Every range from the LV track's start on (t = 50 s: 56 of the 60) joined the graph.
    assert len(graph.branches.samples) == 56

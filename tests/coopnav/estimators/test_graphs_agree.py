"""Safety net: the two-vehicle graph and a two-vehicle fleet graph solve one problem.

Both build the same factors from the same stream (an origin prior per vehicle,
one odometry factor per DR increment between range times, one range factor
per range), so they must reach the same minimum. The correction is compared
at every range time: the two-vehicle graph reports it directly, the fleet
graph gives each vehicle's smoothed position, from which the correction is
``(LV smoothed - LV DR) - (FV smoothed - FV DR)``.

Tolerance. Both end with ``polish``, stopped by a relative cost decrease of
``rel_tol`` (1e-12, :func:`coopnav.estimators.graph.polish.tight_lm`); at such
a point the cost is within ``rel_tol * J`` of the minimum, so any direction is
within ``sqrt(2 rel_tol J)`` standard deviations of it, the correction's sigma
coming from the graph, and two such solutions within twice that
(``tolerances.solver_tolerance``). Fixed-lag smoothers are not exact:
what they marginalise is linearised once, and the two graphs keep different
nodes in their windows, so there they agree only statistically, within the
correction's own one sigma.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from tolerances import solver_tolerance

from coopnav.estimators.graph import FleetGraph, GraphConfig, PairGraph
from coopnav.estimators.graph.config import ScaleUnknown
from coopnav.estimators.graph.polish import tight_lm
from coopnav.estimators.parts import Mode, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray, rotate
from coopnav.io.log import read_log
from coopnav.messages import Message, NavSample, RangeMeasurement

SAMPLE = Path(__file__).parents[3] / "datasets" / "sample-ftl" / "mission.bag"
PAIR = Pair(fv="fv", lv="lv")
#: The relative and absolute cost-decrease stopping rule both graphs' final solves use.
REL_TOL: float = tight_lm().getRelativeErrorTol()
ABS_TOL: float = tight_lm().getAbsoluteErrorTol()


def synthetic(seed: int, lv_bias_deg: float, fv_bias_deg: float, outlier: bool) -> list[NavSample | RangeMeasurement]:
    """LV straight east at 1.5 m/s, FV circling behind it; DR turned by compass biases; noisy ranges."""
    t = np.arange(0.0, 901.0)
    w = 2.0 * math.pi / 400.0
    lv = np.stack([np.zeros_like(t), 1.5 * t], axis=-1)
    ring = np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)
    fv = lv + np.array([-170.0, -60.0]) + 80.0 * ring
    rng = np.random.default_rng(seed)
    msgs: list[NavSample | RangeMeasurement] = []
    for name, pos, bias_deg in (("lv", lv, lv_bias_deg), ("fv", fv, fv_bias_deg)):
        beta = math.radians(bias_deg)
        dr = pos[0] + rotate(pos - pos[0], beta)
        step = np.gradient(dr, axis=0)
        heading = np.arctan2(step[:, 1], step[:, 0])
        speed = np.hypot(step[:, 0], step[:, 1])
        msgs += [NavSample(float(ti), name, float(p[0]), float(p[1]), 10.0, float(h), float(s))
                 for ti, p, h, s in zip(t, dr, heading, speed, strict=True)]  # fmt: skip
    for i in range(0, t.size, 10):
        r = float(np.linalg.norm(fv[i] - lv[i])) + 0.5 * float(rng.standard_normal())
        if outlier and i == 300:
            r += 80.0
        msgs.append(RangeMeasurement(float(t[i]), "fv", "lv", r, 0.5))
    return sorted(msgs, key=lambda m: (m.t, isinstance(m, RangeMeasurement)))  # DR first at each time


def dr_at(records: Sequence[Message], vehicle: str, times: list[float]) -> FloatArray:
    track = DrTrack(vehicle)
    for r in records:
        if isinstance(r, NavSample) and r.vehicle == vehicle:
            track.add(DrPose.of(r))
    return np.array([(p.north, p.east) for p in map(track.at, times)])


def compare(records: Sequence[Message], mode: Mode) -> tuple[float, float]:
    """Largest correction difference between the two graphs and the tolerance it must meet (m)."""
    # The same noise in both: the fleet view does not calibrate (the pair's is tested in graph/calibrate).
    # The same scales: the uncalibrated pair batch holds them, where the fleet batch would find them
    # (tested in graph/test_fleet_odometry_scales); the incremental modes both carry them.
    held: ScaleUnknown = "off" if mode == "batch" else "auto"
    config = GraphConfig(pair=PAIR, solver=SolverConfig(mode=mode), calibrate="off", scale_unknown=held)
    pair, fleet = PairGraph(config), FleetGraph(config)
    for r in records:
        pair.add(r)
        fleet.add(r)
    pair.finalize()
    fleet.finalize()
    times = sorted({r.t for r in records if isinstance(r, RangeMeasurement)})
    if mode == "fixed-lag":  # only the window is still in the solver
        times = [t for t in times if t >= times[-1] - SolverConfig().lag_s / 2]
    estimates = [pair.estimate(t) for t in times]
    c_pair = np.array([(e.offset_north, e.offset_east) for e in estimates])
    c_fleet = (fleet.trajectory("lv", times).positions - dr_at(records, "lv", times)) - (
        fleet.trajectory("fv", times).positions - dr_at(records, "fv", times)
    )
    sigma = max(math.sqrt(max(np.linalg.eigvalsh(np.reshape(e.covariance, (2, 2))))) for e in estimates)
    diff = float(np.max(np.hypot(*(c_pair - c_fleet).T)))
    if mode == "fixed-lag":
        return diff, sigma
    cost, n = float(fleet.graph().error(fleet.solution())), int(fleet.graph().size())
    return diff, solver_tolerance(sigma, cost, REL_TOL, ABS_TOL, n_terms=n, solutions=2)


@pytest.mark.parametrize("mode", ["batch", "isam2", "fixed-lag"])
def test_sample_log_same_answer(mode: Mode) -> None:
    records = list(read_log(SAMPLE).records)
    diff, tol = compare(records, mode)
    assert diff <= tol


@pytest.mark.parametrize("mode", ["batch", "isam2", "fixed-lag"])
@pytest.mark.parametrize(("seed", "lv_bias", "fv_bias", "outlier"), [(0, 0.0, 0.0, False), (1, -3.0, 2.0, True)])
def test_synthetic_missions_same_answer(mode: Mode, seed: int, lv_bias: float, fv_bias: float, outlier: bool) -> None:
    diff, tol = compare(synthetic(seed, lv_bias, fv_bias, outlier), mode)
    assert diff <= tol

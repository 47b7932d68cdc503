"""Every estimator finds the same constant correction on noiseless constant-offset data.

The scenario: no compass bias and no speed scale error, so each vehicle's DR is
its true track shifted by a constant. The LV's DR is its truth (``e_LV = 0``);
the FV's DR is its truth plus ``FV_DR_SHIFT``, so ``e_FV = -FV_DR_SHIFT`` and the
true correction ``c = e_LV - e_FV = FV_DR_SHIFT`` at every instant. The LV
runs straight east at 1.5 m/s; the FV circles a point behind it, 100-260 m
away, which gives every direction of baseline. Ranges every 10 s are exact
slant ranges reported with ``sigma_m = 0.01``, so every prior is negligible
against them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from coopnav.estimators.closed_form import ClosedFormConfig, ClosedFormEstimator
from coopnav.estimators.ekf import EkfConfig, EkfEstimator
from coopnav.estimators.graph import FleetGraph, GraphConfig, PairGraph
from coopnav.estimators.parts import Gate, Mode, SolverConfig
from coopnav.estimators.protocol import Estimator
from coopnav.frames import FloatArray, rotate
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.models.drift import DriftPrior

LV_SPEED = 1.5
LV_DEPTH, FV_DEPTH = 10.0, 20.0
FV_CENTRE = (-170.0, -60.0)  # the FV's circle centre relative to the LV (north, east)
FV_RADIUS = 80.0
FV_PERIOD_S = 400.0
FV_DR_SHIFT = (3.0, -4.0)  # FV DR minus FV truth: the true correction
DURATION_S = 1200
RANGE_EVERY_S = 10
SIGMA_M = 0.01
TRUE_C = np.array(FV_DR_SHIFT)


def true_tracks(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """True positions and velocities ``(T, 2)`` of the LV and the FV."""
    lv = np.stack([np.zeros_like(t), LV_SPEED * t], axis=-1)
    lv_vel = np.stack([np.zeros_like(t), np.full_like(t, LV_SPEED)], axis=-1)
    w = 2.0 * math.pi / FV_PERIOD_S
    ring = np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)
    fv = lv + np.array(FV_CENTRE) + FV_RADIUS * ring
    fv_vel = lv_vel + FV_RADIUS * w * np.stack([-ring[:, 1], ring[:, 0]], axis=-1)
    return lv, lv_vel, fv, fv_vel


def constant_offset_stream(duration_s: int = DURATION_S) -> list[Message]:
    """Both DR streams at 1 Hz and the exact ranges, in time order (DR before the range at each second)."""
    t = np.arange(duration_s + 1, dtype=np.float64)
    lv, lv_vel, fv, fv_vel = true_tracks(t)
    fv_dr = fv + TRUE_C
    slant = np.hypot(np.linalg.norm(fv - lv, axis=-1), FV_DEPTH - LV_DEPTH)
    msgs: list[Message] = []
    for i, ti in enumerate(t.tolist()):
        for name, pos, vel, depth in (("lv", lv[i], lv_vel[i], LV_DEPTH), ("fv", fv_dr[i], fv_vel[i], FV_DEPTH)):
            heading = math.atan2(vel[1], vel[0])
            msgs.append(NavSample(ti, name, float(pos[0]), float(pos[1]), depth, heading, float(np.hypot(*vel))))
        if i > 0 and i % RANGE_EVERY_S == 0:
            msgs.append(RangeMeasurement(ti, "fv", "lv", float(slant[i]), SIGMA_M))
    return msgs


def test_the_stream_holds_the_stated_correction() -> None:
    """The sign convention: every range is ``|d - c|`` (with the depth) for ``c = FV_DR_SHIFT``."""
    msgs = constant_offset_stream()
    navs = {(m.t, m.vehicle): m for m in msgs if isinstance(m, NavSample)}
    ranges = [m for m in msgs if isinstance(m, RangeMeasurement)]
    assert len(ranges) == DURATION_S // RANGE_EVERY_S
    horizontal = []
    for r in ranges:
        fv, lv = navs[(r.t, "fv")], navs[(r.t, "lv")]
        d = np.array([fv.north - lv.north, fv.east - lv.east])
        assert r.range_m == pytest.approx(math.hypot(float(np.linalg.norm(d - TRUE_C)), FV_DEPTH - LV_DEPTH), abs=1e-9)
        horizontal.append(float(np.linalg.norm(d - TRUE_C)))
    assert 100.0 <= min(horizontal) < 110.0
    assert 250.0 < max(horizontal) <= 300.0
    # A constant correction needs rich geometry: the FV sees the LV from every side of its circle.
    bearings = [math.atan2(n.east - navs[(n.t, "lv")].east, n.north - navs[(n.t, "lv")].north)
                for (_, v), n in navs.items() if v == "fv"]  # fmt: skip
    assert max(bearings) - min(bearings) > math.radians(60.0)


#: The FG models a compass bias as each origin's unknown heading. Ranges see neither a common
#: translation nor a common rotation of the two tracks; with the default 3 deg compass prior the
#: origins' position priors (centred on DR, which is 5 m off in the relative frame) turn the whole
#: solution by 3.4 mrad, 37 cm at the final 108 m separation (see the test below). This scenario
#: has no compass bias, so the graph is told so; then its rotation is pinned like the EKF's offset
#: model and the closed form, which have no rotation at all.
EXACT_COMPASS = DriftPrior(origin_sigma_m=10.0, compass_bias_sigma_deg=1e-3)
FG_PRIOR = DriftPrior(origin_sigma_m=10.0)


def _fg(mode: Mode, prior: DriftPrior) -> Callable[[], Estimator]:
    return lambda: PairGraph(GraphConfig(solver=SolverConfig(mode=mode), prior=prior))


EKF_CONFIG = EkfConfig(model="offset", offset_rate_percent_dt=1e-6, gate=Gate(probability=1.0),
                       prior=DriftPrior(origin_sigma_m=10.0))  # fmt: skip

ESTIMATORS: dict[str, Callable[[], Estimator]] = {
    "closed-form two-point": lambda: ClosedFormEstimator(ClosedFormConfig(method="two-point")),
    "closed-form multi-point": lambda: ClosedFormEstimator(ClosedFormConfig(method="multi-point")),
    # gate_probability=1.0: with the default 0.999 gate and 1 cm ranges the EKF locks out (its module
    # docstring says so): the first update, linearised 5 m from the truth, leaves it overconfident and
    # 68 of the 120 ranges are rejected; it ends 10.4 cm off. Ungated it ends 3.4 mm off (the first
    # linearisation's residue), the same number as with the gate and the ranges told to be 5 cm.
    "ekf offset": lambda: EkfEstimator(EKF_CONFIG),
    "fg batch": _fg("batch", EXACT_COMPASS),
    "fg isam2": _fg("isam2", EXACT_COMPASS),
    "fg fixed-lag": _fg("fixed-lag", EXACT_COMPASS),
}


@pytest.fixture(scope="module")
def stream() -> list[Message]:
    return constant_offset_stream()


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_every_estimator_finds_the_constant_correction(name: str, stream: list[Message]) -> None:
    est = ESTIMATORS[name]()
    for msg in stream:
        est.add(msg)
    out = est.estimate()
    assert out.t == float(DURATION_S)
    err = float(np.linalg.norm(out.offset - TRUE_C))
    # Measured: closed forms 1.6e-14 m, EKF 3.4 mm, factor graph 0.31-0.39 mm (all three modes).
    assert err < 0.01, (name, out.offset)
    assert np.all(np.isfinite(out.cov))
    assert float(np.trace(out.cov)) < 1.0  # and each says it is well determined


@pytest.mark.parametrize("mode", ["batch", "isam2", "fixed-lag"])
def test_factor_graph_default_compass_prior_turns_the_whole_solution(mode: Mode, stream: list[Message]) -> None:
    """With a 3 deg compass prior the FG's error is the unobservable common rotation, nothing else."""
    # The fleet view of the same graph shows each vehicle's smoothed track.
    est = FleetGraph(GraphConfig(solver=SolverConfig(mode=mode), prior=FG_PRIOR))
    for msg in stream:
        est.add(msg)
    est.finalize()
    out = est.estimate()
    turns = []
    for name in ("lv", "fv"):
        track = est.trajectory(name)
        turns.append(float(track.heading[-1]) - est.tracks[name].at(float(track.t[-1])).heading)
    # Both tracks turned by the same angle (measured 0.073 mrad, equal to 1.3e-10 rad; 3.4 mrad while
    # the LV's origin was pinned as tightly as the FV's, before the unknown initial offset)... The
    # bound is the model's, not a rounding's: in batch and isam2 polish's rule leaves the difference
    # within its 1.5 mrad sigma * sqrt(2e-12) = 2.1 nrad of the exact fit's (``tolerances``), and
    # 1e-6 rad leaves room for fixed-lag's once-linearised marginals while failing a pinned origin.
    assert abs(turns[0] - turns[1]) < 1e-6, turns
    assert abs(turns[0]) < math.radians(FG_PRIOR.compass_bias_sigma_deg), turns
    raw = float(np.linalg.norm(out.offset - TRUE_C))
    # ...and undoing that turn about the FV (c = estimated LV - FV relative position + d) leaves nothing.
    fv, lv = est.tracks["fv"].at(out.t), est.tracks["lv"].at(out.t)
    d = np.array([fv.north - lv.north, fv.east - lv.east])
    untangled = rotate(out.offset - d, -turns[0]) + d
    assert float(np.linalg.norm(untangled - TRUE_C)) < 1e-3  # measured 4 um
    # The raw error is well inside what the FG reports: the rotation is a 3 deg prior's to pick.
    assert raw**2 < float(np.trace(out.cov))

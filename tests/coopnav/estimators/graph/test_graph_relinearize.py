"""Tests for coopnav.estimators.graph.relinearize: iSAM2's thresholds per variable type."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest
from tolerances import EPS

from coopnav.errors import ConfigError
from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph import core as core_module
from coopnav.estimators.graph.isam2 import RELINEARIZE_THRESHOLD, Isam2Solver
from coopnav.estimators.graph.relinearize import (
    FRACTION,
    MIN_RANGE_M,
    RANGE_UNKNOWN_THRESHOLD,
    WEIGHT_CHANGE,
    Thresholds,
    thresholds,
)
from coopnav.estimators.parts import Kernel, OdometryNoise, RobustKernel, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.models.robust import CAUCHY_K

PAIR = Pair(fv="fv", lv="lv")
RANGE_SIGMA_M = 0.5
#: The LV's DR distance reads this much too long: the scale unknown has something to find.
LV_SCALE = 0.004


def test_each_threshold_is_where_the_linearisation_errs_by_the_fraction_of_its_sigma() -> None:
    odometry = {"lv": OdometryNoise(along_sigma_frac=0.01, cross_sigma_frac=0.0005)}
    cfg = GraphConfig(odometry_by_vehicle=odometry, robust=RobustKernel("none"))
    got = thresholds(cfg, RANGE_SIGMA_M)
    # Without a kernel: a range at the smallest distance, its end moved across by the position
    # threshold, changes by d^2 / (2 r) beyond its linearisation.
    assert got.position_m**2 / (2.0 * MIN_RANGE_M) == pytest.approx(FRACTION * RANGE_SIGMA_M, rel=8 * EPS)
    # A DR increment turned by the heading threshold: its end's second-order move over the smallest
    # fraction (the LV's cross-track 0.0005, below the default's 0.001) is the fraction of its sigma.
    assert got.heading_rad**2 / 2.0 == pytest.approx(FRACTION * 0.0005, rel=8 * EPS)
    # The scale: ds^2 L against the smallest along-track fraction (the default's 0.002) times L.
    assert got.odometry_scale**2 == pytest.approx(FRACTION * OdometryNoise().along_sigma_frac, rel=8 * EPS)
    assert got.range_unknown == RANGE_UNKNOWN_THRESHOLD


@pytest.mark.parametrize("kind", ["huber", "cauchy"])
def test_a_robust_kernel_bounds_the_position_by_its_weights_change(kind: Kernel) -> None:
    robust = RobustKernel(kind, {"huber": 1.345, "cauchy": CAUCHY_K}[kind])
    got = thresholds(GraphConfig(robust=robust), RANGE_SIGMA_M)
    # The weight of a residual moved by d changes by at most d / (k sigma): WEIGHT_CHANGE there,
    # below the curvature bound (sqrt(2 * 0.1 * 0.5) = 0.32 m against 0.17 m and 0.30 m).
    assert got.position_m / (robust.k * RANGE_SIGMA_M) == pytest.approx(WEIGHT_CHANGE, rel=8 * EPS)
    assert got.position_m < math.sqrt(2.0 * FRACTION * RANGE_SIGMA_M * MIN_RANGE_M)


def test_the_map_has_every_variable_type_at_its_dimension() -> None:
    got = Thresholds(0.1, 0.02, 0.01).threshold_map()
    assert got.size() == 4  # poses (3), odometry scales (1), range unknowns (1), beacons (2)


def test_a_bad_threshold_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"position_m"):
        Thresholds(0.0, 0.02, 0.01)
    with pytest.raises(ConfigError, match=r"range_sigma_m"):
        thresholds(GraphConfig(), -1.0)


def _stream(hours: float = 0.25, every_s: int = 15) -> list[Message]:
    """The LV straight north at 1.5 m/s (its DR distance ``1 + LV_SCALE`` too long), the FV circling; exact ranges."""
    t = np.arange(0.0, hours * 3600.0 + 1.0)
    lv = np.stack([1.5 * t, np.zeros_like(t)], -1)
    fv = lv + np.stack([-150.0 + 60.0 * np.cos(t / 200.0), -80.0 + 60.0 * np.sin(t / 200.0)], -1)
    msgs: list[Message] = []
    for name, truth, scale in (("lv", lv, LV_SCALE), ("fv", fv, 0.0)):
        dr = truth[0] + (truth - truth[0]) * (1.0 + scale)
        step = np.gradient(dr, axis=0)
        heading, speed = np.arctan2(step[:, 1], step[:, 0]), np.hypot(step[:, 0], step[:, 1])
        msgs += [NavSample(float(ti), name, float(p[0]), float(p[1]), 0.0, float(h), float(v))
                 for ti, p, h, v in zip(t, dr, heading, speed, strict=True)]  # fmt: skip
    idx = np.arange(every_s, t.size, every_s)
    ranges = np.linalg.norm(lv[idx] - fv[idx], axis=-1)
    # Stamped just after the DR sample of its time, as a modem reply is.
    msgs += [RangeMeasurement(float(t[i]) + 1e-3, "fv", "lv", float(r), RANGE_SIGMA_M)
             for i, r in zip(idx, ranges, strict=True)]  # fmt: skip
    msgs.sort(key=lambda m: float(getattr(m, "t", 0.0)))
    return msgs


def _run(mode: str) -> PairGraph:
    graph = PairGraph(GraphConfig(pair=PAIR, solver=SolverConfig(mode=mode)))  # type: ignore[arg-type]
    for msg in _stream():
        graph.add(msg)
    return graph


def _relinearized(graph: PairGraph) -> int:
    solver = graph.core.solver
    assert isinstance(solver, Isam2Solver)
    return solver.relinearized


@pytest.mark.parametrize("mode", ["isam2", "fixed-lag"])
def test_the_scale_unknowns_no_longer_relinearise_every_node(mode: str, monkeypatch: pytest.MonkeyPatch) -> None:
    derived = _run(mode)
    want = thresholds(derived.config, RANGE_SIGMA_M)
    assert derived.core.relinearize_thresholds() == want
    # The former single threshold everywhere, for comparison.
    uniform = Thresholds(RELINEARIZE_THRESHOLD, RELINEARIZE_THRESHOLD, RELINEARIZE_THRESHOLD)
    monkeypatch.setattr(core_module, "thresholds", lambda *_: uniform)
    before = _run(mode)
    assert before.core.relinearize_thresholds() == uniform
    # Measured: 846 against 2,954 (isam2), 868 against 2,843 (fixed-lag).
    assert _relinearized(derived) < _relinearized(before) / 3
    # What the thresholds promise: the linearisations differ by a tenth of a sigma, and so do the
    # estimates (measured: the LV's scale 1.5e-7 apart, its sigma 1.4e-3).
    key = derived.core.scale_keys["lv"]
    sigma = float(np.sqrt(derived.core.solver.joint_covariance([key])[0, 0]))
    assert abs(derived.core.scales()["lv"] - before.core.scales()["lv"]) < FRACTION * sigma


def test_beacons_and_range_unknowns_have_their_own_key_characters() -> None:
    cfg = GraphConfig(pair=PAIR, beacons={"buoy": (0.0, 0.0)}, solver=SolverConfig(mode="isam2"))
    core = PairGraph(cfg).core
    beacon = core.static("buoy", 0.0)
    bias = core.static("fv~lv", 0.0)
    assert chr(gtsam.Symbol(beacon).chr()) == "b"
    assert chr(gtsam.Symbol(bias).chr()) == "s"

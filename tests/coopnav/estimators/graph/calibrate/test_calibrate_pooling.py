"""Tests for coopnav.estimators.graph.calibrate.pooling: which groups share a factor, and the bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import float_tolerance

from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph.calibrate import pooling
from coopnav.estimators.graph.calibrate.redundancy import Components
from coopnav.estimators.parts import OdometryNoise


def _comps(redundancy: dict[str, float], factors: dict[str, float] | None = None) -> Components:
    """Components with given group redundancies and factors (the sums follow)."""
    f = factors or {}
    sums = {g: r * f.get(g, 1.0) for g, r in redundancy.items()}
    empty = np.zeros(0)
    return Components(empty, empty, dict.fromkeys(redundancy, empty), sums, redundancy, 0, "exact",
                      lambda x: x, None, empty)  # fmt: skip


def _vehicle(v: str, along: float, cross: float, heading: float) -> dict[str, float]:
    return {f"odometry.{v}.along": along, f"odometry.{v}.cross": cross, f"odometry.{v}.heading": heading}


def _by_name(pools: list[pooling.Pool]) -> dict[str, tuple[str, ...]]:
    return {p.name: p.members for p in pools}


def test_the_bound_is_a_sigma_known_to_a_quarter() -> None:
    assert pytest.approx(8.0) == pooling.MIN_REDUNDANCY
    # A factor's SE sqrt(2 / r), a sigma's half of it.
    assert math.sqrt(2.0 / pooling.MIN_REDUNDANCY) / 2.0 == pytest.approx(pooling.SIGMA_ACCURACY)


def test_strong_groups_stand_alone_and_weak_ones_pool_position_vehicle_then_all() -> None:
    r = {**_vehicle("a", 9.0, 9.0, 9.0), **_vehicle("b", 5.0, 4.0, 10.0), **_vehicle("c", 3.0, 2.0, 4.0),
         **_vehicle("d", 0.5, 0.2, 1.0), **_vehicle("e", 9.0, 0.3, 2.0), "range.a~b": 300.0}  # fmt: skip
    got = _by_name(pooling.pools(_comps(r)))
    for k in ("along", "cross", "heading"):
        assert got[f"odometry.a.{k}"] == (f"odometry.a.{k}",)
    assert got["odometry.b.heading"] == ("odometry.b.heading",)
    assert got["odometry.b.position"] == ("odometry.b.along", "odometry.b.cross")
    assert got["odometry.c"] == ("odometry.c.along", "odometry.c.cross", "odometry.c.heading")
    assert got["odometry.e.along"] == ("odometry.e.along",)
    # What no vehicle pool carries goes to the one pool of every vehicle.
    assert got["odometry"] == ("odometry.d.along", "odometry.d.cross", "odometry.d.heading", "odometry.e.cross",
                               "odometry.e.heading")  # fmt: skip
    assert got["range.a~b"] == ("range.a~b",)


def test_a_pooled_factor_is_the_pools_square_sum_over_its_redundancy() -> None:
    r = _vehicle("c", 3.0, 2.0, 4.0)
    f = {"odometry.c.along": 2.0, "odometry.c.cross": 5.0, "odometry.c.heading": 1.0}
    (pool,) = pooling.pools(_comps(r, f))
    assert pool.factor == pytest.approx((3 * 2 + 2 * 5 + 4 * 1) / 9.0)
    assert pool.stepped


def test_the_last_pool_short_of_the_bound_steps_only_when_it_rejects_the_value_or_stepped_before() -> None:
    r = _vehicle("d", 1.0, 0.5, 0.5)  # r = 2: the factor's SE is 1
    (quiet,) = pooling.pools(_comps(r, dict.fromkeys(r, 2.5)))  # 1.5 SE from 1
    (loud,) = pooling.pools(_comps(r, dict.fromkeys(r, 3.5)))  # 2.5 SE from 1
    (again,) = pooling.pools(_comps(r, dict.fromkeys(r, 2.5)), engaged={"odometry"})
    assert (quiet.stepped, loud.stepped, again.stepped) == (False, True, True)
    assert not loud.calibrated


def test_a_step_is_bounded_to_100_and_a_calibration_to_1e4_in_variance() -> None:
    assert pooling.bounded(1.0, 4.0, 1.0) == (2.0, False)
    for (value, factor, start), (want, at_bound) in {
        (1.0, 1e6, 1.0): (10.0, False),  # one step: at most 100 in variance
        (50.0, 1e2, 1.0): (100.0, True),  # the whole calibration: at most 1e4
        (0.02, 0.0, 1.0): (0.01, True),  # an exact log's zero factor
    }.items():
        got, bound = pooling.bounded(value, factor, start)
        assert got == pytest.approx(want)
        assert bound == at_bound


def test_stepping_scales_each_member_and_converges_at_a_bound() -> None:
    cfg = GraphConfig(odometry=OdometryNoise(0.002, 0.001, 0.5), range_sigma_by_link={"a~b": 0.5})
    r = {**_vehicle("a", 3.0, 2.0, 4.0), "range.a~b": 300.0}
    comps = _comps(r, {**dict.fromkeys(_vehicle("a", 0, 0, 0), 4.0), "range.a~b": 0.0})
    start = {g: pooling.group_value(cfg, g) for g in r}
    new, converged = pooling.stepped(cfg, start, pooling.pools(comps), {})
    noise = new.odometry_of("a")
    assert (noise.along_sigma_frac, noise.cross_sigma_frac, noise.heading_walk_deg_per_sqrt_h) == pytest.approx(
        (0.004, 0.002, 1.0))  # fmt: skip
    assert new.range_sigma_by_link["a~b"] == pytest.approx(0.05)  # a step of at most 100 in variance
    assert not converged
    near = _comps(r, {**dict.fromkeys(_vehicle("a", 0, 0, 0), 1.01), "range.a~b": 0.0})
    held = dict(start) | {"range.a~b": 0.05 * math.sqrt(pooling.MAX_CHANGE)}  # range already at its floor
    _, converged = pooling.stepped(new, held, pooling.pools(near), {})
    assert converged


def test_a_pool_brings_its_members_back_to_their_configured_ratio() -> None:
    # The FV's along track stood alone before and doubled its sigma; pooled now with its cross
    # track, both take the pool's one factor against their starting values.
    cfg = GraphConfig(odometry=OdometryNoise(0.002, 0.001, 0.5))
    start = {g: pooling.group_value(cfg, g) for g in _vehicle("a", 0, 0, 0)}
    drifted = pooling.with_values(cfg, {"odometry.a.along": 0.004})
    r = _vehicle("a", 4.0, 4.0, 20.0)  # together at the bound, each too weak alone
    # Square sums at the current sigmas: the along track's residuals read a quarter as large,
    # whitened by twice its start.
    comps = _comps(r, {"odometry.a.along": 0.25 * 3.0, "odometry.a.cross": 3.0, "odometry.a.heading": 1.0})
    pools = pooling.pools(comps)
    assert _by_name(pools)["odometry.a.position"] == ("odometry.a.along", "odometry.a.cross")
    new, _ = pooling.stepped(drifted, start, pools, {})
    noise = new.odometry_of("a")
    rel = float_tolerance(1.0, 12)  # phi's sums, ratios and square roots: a dozen roundings
    # phi = (4 * 0.75 * 2^2 + 4 * 3 * 1) / 8 = 3 against the start: both at sqrt(3) times their start.
    assert noise.along_sigma_frac == pytest.approx(0.002 * math.sqrt(3.0), rel=rel)
    assert noise.cross_sigma_frac == pytest.approx(0.001 * math.sqrt(3.0), rel=rel)
    assert noise.heading_walk_deg_per_sqrt_h == pytest.approx(0.5, rel=rel)  # alone, its factor 1

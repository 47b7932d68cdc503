"""Tests for coopnav.estimators.graph.calibrate.redundancy: hat diagonals, groups and Förstner factors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from calibration_logs import PAIR, STATED, log, solved_core
from tolerances import float_tolerance, monte_carlo_tolerance

from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph.calibrate import redundancy
from coopnav.estimators.parts import RobustKernel


def test_redundancies_lie_in_0_1_and_sum_to_m_minus_n() -> None:
    core = solved_core(log(0.5, along=0.002), GraphConfig(pair=PAIR))
    comps = redundancy.variance_components(core, core.solution())
    m, n = comps.redundancy.size, comps.unknowns
    assert comps.method == "exact"
    # trace(H) = n exactly; the Bayes tree's marginals are exact up to rounding: eps times the
    # information's condition (3.8e10 here: 8e-6) for each redundancy, m of them in the sum
    # (measured 9e-9 off the sum, 5e-12 below 0). A miscounted unknown is 1 off.
    info, _ = core.factors().linearize(core.solution()).hessian()
    cond = float(np.linalg.cond(info))
    assert comps.redundancy.sum() == pytest.approx(m - n, abs=float_tolerance(1.0, m, cond))
    assert comps.redundancy.min() >= -float_tolerance(1.0, 1, cond)
    assert comps.redundancy.max() <= 1 + float_tolerance(1.0, 1, cond)
    assert set(comps.groups) == {"range.fv~lv", *(f"odometry.{v}.{k}" for v in ("lv", "fv")
                                                   for k in ("along", "cross", "heading"))}  # fmt: skip
    for g, r in comps.group_redundancy.items():
        assert comps.factors[g] == pytest.approx(comps.sums[g] / r)


def test_hutchinson_probes_agree_with_the_exact_redundancies_within_their_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    core = solved_core(log(0.5, along=0.002), GraphConfig(pair=PAIR))
    exact = redundancy.variance_components(core, core.solution())
    monkeypatch.setattr(redundancy, "EXACT_MAX_FACTORS", 0)
    probed = redundancy.variance_components(core, core.solution(), seed=1)
    assert probed.method == "hutchinson"
    for name, rows in exact.groups.items():
        p = rows.size - exact.group_redundancy[name]
        # Per probe the group's sum has variance <= 2 p (hat_diagonal); at least FIRST_PROBES were run
        # (p floored at 1e-3, so that a group with almost no share of the unknowns still allows the
        # probes' rounding), within Z_MONTE_CARLO standard errors.
        bound = monte_carlo_tolerance(math.sqrt(2.0 * max(p, 1e-3)), redundancy.FIRST_PROBES)
        assert abs(probed.group_redundancy[name] - exact.group_redundancy[name]) <= bound


def test_an_exact_log_gives_zero_variance_factors() -> None:
    core = solved_core(log(0.0), GraphConfig(pair=PAIR, robust=RobustKernel("none")))
    comps = redundancy.variance_components(core, core.solution())
    # Exact DR and ranges, but each range is stamped 1 ms after the truth it measured: at under
    # 1 m/s that leaves at most 1 mm against the 0.5 m sigma, a factor of (1e-3 / 0.5)^2.
    assert max(comps.factors.values()) < (1e-3 / STATED) ** 2


def test_the_kernel_consistency_is_one_without_a_kernel_and_below_one_with_one() -> None:
    assert redundancy.kernel_consistency(RobustKernel("none")) == pytest.approx(1.0)
    cauchy = redundancy.kernel_consistency(RobustKernel("cauchy", 2.3849))
    huber = redundancy.kernel_consistency(RobustKernel("huber", 1.345))
    assert 0.5 < cauchy < 1.0
    assert 0.5 < huber < 1.0

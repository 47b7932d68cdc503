"""Tests for tests/tolerances.py: each bound holds on the problem it is derived for, and is attained."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import (
    EPS,
    LIBM_ULPS,
    float_tolerance,
    forward_difference_tolerance,
    fraction_tolerance,
    monte_carlo_tolerance,
    range_dilution,
    solver_tolerance,
    std_tolerance,
)


def test_solver_tolerance_is_the_largest_move_the_cost_gap_allows() -> None:
    # A quadratic cost J* + 1/2 dx^T H dx: of every dx with the gap rel_tol * J*, the largest move of
    # a^T x is sqrt(2 gap a^T H^-1 a), reached along H^-1 a.
    rng = np.random.default_rng(3)
    m = rng.standard_normal((4, 4))
    h = m @ m.T + 0.1 * np.eye(4)
    a = rng.standard_normal(4)
    cost, rel_tol = 50.0, 1e-12
    sigma = math.sqrt(float(a @ np.linalg.solve(h, a)))
    bound = solver_tolerance(sigma, cost, rel_tol)
    along = np.linalg.solve(h, a)
    dx = along * math.sqrt(2.0 * rel_tol * cost / float(along @ h @ along))
    assert 0.5 * float(dx @ h @ dx) == pytest.approx(rel_tol * cost, rel=1e-9)
    assert float(a @ dx) == pytest.approx(bound, rel=1e-9)
    for _ in range(100):  # any other direction with the same gap moves a^T x less
        d = rng.standard_normal(4)
        d *= math.sqrt(2.0 * rel_tol * cost / float(d @ h @ d))
        assert abs(float(a @ d)) <= bound * (1.0 + 1e-9)
    assert solver_tolerance(sigma, cost, rel_tol, solutions=2) == 2.0 * bound


def test_solver_tolerance_floors() -> None:
    # An exact fit (cost 0) stops on the absolute rule; a rule below the cost's rounding stops at that.
    assert solver_tolerance(1.0, 0.0, 1e-12, 1e-12) == math.sqrt(2e-12)
    assert solver_tolerance(1.0, 1.0, 1e-20, n_terms=10) == math.sqrt(2.0 * 10 * EPS)


def test_float_tolerance_bounds_a_long_sum() -> None:
    values = np.random.default_rng(5).uniform(0.0, 1000.0, 10_000)
    exact = math.fsum(values.tolist())
    running = 0.0
    for v in values.tolist():  # the worst order: one rounding per addition onto a growing total
        running += v
    assert abs(running - exact) <= float_tolerance(exact, len(values))


def test_monte_carlo_tolerances_are_z_standard_errors() -> None:
    assert monte_carlo_tolerance(2.0, 400) == pytest.approx(5.0 * 2.0 / 20.0)
    assert fraction_tolerance(0.5, 100) == pytest.approx(5.0 * 0.05)
    assert std_tolerance(1.0, 51) == pytest.approx(5.0 / 10.0)
    # A one-in-a-million false alarm: erfc(z / sqrt(2)).
    assert math.erfc(5.0 / math.sqrt(2.0)) < 1e-6


def test_range_dilution_is_the_fix_s_worst_amplification() -> None:
    # Two ranges at right angles: a metre of range error moves the fix a metre at most.
    assert range_dilution(np.array([[100.0, 0.0], [0.0, 100.0]]), np.zeros(2), np.zeros(2)) == pytest.approx(1.0)
    # Nearly collinear ranges (3 degrees apart): the along-baseline error is amplified, by
    # 1 / (sqrt(2) sin(1.5 deg)) = 27 across the pair's bisector.
    half = math.radians(1.5)
    points = 100.0 * np.array([[math.cos(half), math.sin(half)], [math.cos(half), -math.sin(half)]])
    assert range_dilution(points, np.zeros(2), np.zeros(2)) == pytest.approx(1.0 / (math.sqrt(2.0) * math.sin(half)))


def test_forward_difference_tolerance_bounds_both_errors() -> None:
    # exp at 1: f = f' = f'' = e. Too large a step is truncation-bound, too small a rounding-bound;
    # the bound holds at each.
    for step in (1e-2, 1e-6, 1e-10):
        numeric = (math.exp(1.0 + step) - math.exp(1.0)) / step
        bound = forward_difference_tolerance(step, math.exp(1.0 + step), math.exp(1.0 + step), n_ops=LIBM_ULPS)
        assert abs(numeric - math.e) <= bound
    assert forward_difference_tolerance(1e-2, 1.0, 1.0) == pytest.approx(5e-3, rel=1e-9)
    # A range from the fix itself has no direction: the others decide; none left, no fix.
    on_end = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]])
    assert range_dilution(on_end, np.zeros(2), np.zeros(3)) == pytest.approx(1.0)
    assert range_dilution(np.zeros((2, 2)), np.zeros(2), np.zeros(2)) == math.inf

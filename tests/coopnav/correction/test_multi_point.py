"""Tests for coopnav.correction.multi_point: least squares over three or more TPs."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from tolerances import float_tolerance, range_dilution

from coopnav.correction import THESIS_LAYOUTS, multi_point_correction, place_test_points, solve_multi_point
from coopnav.correction.lsq import cost_hessian, residuals
from coopnav.correction.multi_point import STEP_ULPS, check_not_collinear, linear_start
from coopnav.errors import GeometryError, MessageError
from coopnav.frames import FloatArray, left_normal, rotate

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

TWO_POINT_LAYOUTS = ["fig37", "fig38", "fig39", "fig40", "fig41", "fig42", "fig46"]

COURSES = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False, allow_infinity=False)
# No mirror ambiguity with three non-collinear TPs, so the offset may be large.
OFFSETS = st.tuples(st.floats(-150.0, 150.0), st.floats(-150.0, 150.0))
DEPTH = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)


def exact_ranges(d: FloatArray, c: FloatArray, dz: FloatArray) -> FloatArray:
    """Slant ranges ``sqrt(|d_i - c|^2 + dz_i^2)``."""
    diff = d - c
    return np.asarray(np.sqrt(np.sum(diff * diff, axis=-1) + dz * dz))


def three_point_layout(name: str) -> FloatArray:
    """A thesis two-TP layout plus a third TP 150 m off the middle of its baseline."""
    d = THESIS_LAYOUTS[name].horizontal
    u = (d[0] - d[1]) / np.hypot(*(d[0] - d[1]))
    third = d.mean(axis=0) + 150.0 * left_normal(u)
    return np.vstack([d, third])


def cost_gradient(c: FloatArray, d: FloatArray, dz: FloatArray, ranges: FloatArray) -> FloatArray:
    """Gradient of 0.5 * sum of squared range residuals, independent of coopnav."""
    diff = c - d
    pred = np.sqrt(np.sum(diff * diff, axis=-1) + dz * dz)
    return np.asarray(np.sum(((pred - ranges) / pred)[:, None] * diff, axis=0))


def exact_tolerance(d: FloatArray, c: FloatArray, dz: FloatArray) -> float:
    """How far the solver may stop from ``c`` on exact ranges (m).

    It stops once a step is below STEP_ULPS ulps of the geometry's scale (the largest TP
    coordinate plus the largest range, as the solver reckons it); the ranges themselves round
    to an ulp of that scale, well inside it. A range error moves the solution by at most the
    geometry's dilution of precision (``tolerances.range_dilution``).
    """
    scale = float(np.max(np.abs(d)) + np.max(exact_ranges(d, c, dz)) + 1.0)
    return float_tolerance(scale, int(STEP_ULPS), range_dilution(d, c, dz))


# --- recovery of a known offset ---------------------------------------------------


@pytest.mark.parametrize("name", TWO_POINT_LAYOUTS)
def test_three_point_layouts_are_not_collinear(name: str) -> None:
    d = three_point_layout(name)
    assert d.shape == (3, 2)
    centred = d - d.mean(axis=0)
    assert float(np.linalg.svd(centred, compute_uv=False)[1]) > 50.0


@SETTINGS
@given(course=COURSES, offset=OFFSETS, dz=st.tuples(DEPTH, DEPTH, DEPTH))
def test_recovers_constant_offset(course: float, offset: tuple[float, float], dz: tuple[float, float, float]) -> None:
    c = np.array(offset)
    depth = np.array(dz)
    for name in TWO_POINT_LAYOUTS:
        d = place_test_points(three_point_layout(name), (0.0, 0.0), course)
        r = exact_ranges(d, c, depth)
        sol = multi_point_correction(d, r, depths_m=depth)
        np.testing.assert_allclose(sol.vector, c, rtol=0.0, atol=exact_tolerance(d, c, depth), err_msg=name)
        assert sol.method == "multi-point"
        assert sol.consistent, name
        assert sol.residual_rms_m < 1e-9, name
        assert sol.range_gap_m == 0.0
        assert sol.alternative is None
        assert 0 <= sol.iterations <= 20, name


@st.composite
def spread_clouds(draw: st.DrawFn) -> FloatArray:
    """3-6 TPs within 500 m of the LV whose thin axis is at least a fifth of the long one."""
    n = draw(st.integers(3, 6))
    coord = st.floats(-500.0, 500.0, allow_nan=False, allow_infinity=False)
    pts = np.array([[draw(coord), draw(coord)] for _ in range(n)])
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    assume(sv[1] >= 20.0 and sv[1] >= 0.2 * sv[0])
    return pts


@SETTINGS
@given(d=spread_clouds(), offset=OFFSETS, data=st.data())
def test_recovers_constant_offset_any_cloud(d: FloatArray, offset: tuple[float, float], data: st.DataObject) -> None:
    depth = np.array(data.draw(st.lists(DEPTH, min_size=len(d), max_size=len(d)), label="dz"))
    c = np.array(offset)
    r = exact_ranges(d, c, depth)
    sol = multi_point_correction(d, r, depths_m=depth)
    np.testing.assert_allclose(sol.vector, c, rtol=0.0, atol=exact_tolerance(d, c, depth))
    assert sol.consistent
    assert sol.residual_rms_m < 1e-9


def test_a_fix_on_its_test_points_is_recovered() -> None:
    # Drawn by test_recovers_constant_offset_any_cloud in a full run only (Hypothesis mixes constants
    # from every loaded module into its examples, so which tests ran changes what a derandomized
    # test draws): three TPs where the FV is, their ranges zero, so only the other two give a
    # direction (``tolerances.range_dilution``).
    d = np.array([[23.0, 5.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 24.0]])
    c, depth = np.array([0.0, 2.05e-204]), np.zeros(5)
    sol = multi_point_correction(d, exact_ranges(d, c, depth), depths_m=depth)
    np.testing.assert_allclose(sol.vector, c, rtol=0.0, atol=exact_tolerance(d, c, depth))


def test_known_example() -> None:
    # A square of TPs around the LV, offset (6, -8), FV 10 m deeper at every TP.
    d = np.array([[100.0, 0.0], [0.0, 100.0], [-100.0, 0.0], [0.0, -100.0]])
    c = np.array([6.0, -8.0])
    depth = np.full(4, 10.0)
    r = exact_ranges(d, c, depth)
    sol = multi_point_correction(d, r, depths_m=depth, range_sigma_m=0.5)
    assert (sol.north, sol.east) == pytest.approx((6.0, -8.0), abs=1e-9)
    est = sol.as_estimate(3.0)
    np.testing.assert_allclose(est.offset, c, atol=1e-9)
    # Exact fit: the covariance is sigma^2 (J^T J)^-1 with slant-range gradients.
    g = (c - d) / r[:, None]
    np.testing.assert_allclose(est.cov, 0.25 * np.linalg.inv(g.T @ g), rtol=1e-9)


def test_order_of_tps_does_not_matter() -> None:
    rng = np.random.default_rng(7)
    d = rng.uniform(-300.0, 300.0, (5, 2))
    depth = rng.uniform(-20.0, 20.0, 5)
    r = exact_ranges(d, np.array([-30.0, 45.0]), depth) + rng.normal(0.0, 1.0, 5)
    a = multi_point_correction(d, r, depths_m=depth)
    perm = np.array([3, 0, 4, 2, 1])
    b = multi_point_correction(d[perm], r[perm], depths_m=depth[perm])
    np.testing.assert_allclose(a.vector, b.vector, atol=1e-9)


@SETTINGS
@given(d=spread_clouds(), offset=OFFSETS, data=st.data())
def test_linear_start_is_exact_for_exact_ranges(
    d: FloatArray, offset: tuple[float, float], data: st.DataObject
) -> None:
    # Differences of the squared range equations are linear in c, with dz^2 moved over:
    # for exact ranges the starting point is already the answer, whatever the depths.
    depth = np.array(data.draw(st.lists(DEPTH, min_size=len(d), max_size=len(d)), label="dz"))
    c = np.array(offset)
    r = exact_ranges(d, c, depth)
    start = linear_start(d[None], depth[None], r[None])
    assert start.shape == (1, 2)
    np.testing.assert_allclose(start[0], c, rtol=0.0, atol=1e-6)


# --- noisy ranges -----------------------------------------------------------------


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_noisy_ranges_give_the_least_squares_fit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    d = rotate(np.array([[-200.0, 100.0], [-200.0, -100.0], [-50.0, 150.0], [-300.0, 0.0], [0.0, -150.0]]), 0.4)
    depth = rng.uniform(-15.0, 15.0, 5)
    c_true = np.array([20.0, -35.0])
    sigma = 0.5
    r = exact_ranges(d, c_true, depth) + rng.normal(0.0, sigma, 5)
    sol = multi_point_correction(d, r, depths_m=depth, range_sigma_m=sigma)
    assert sol.consistent
    # First-order optimality of the range residuals (not of squared ranges).
    np.testing.assert_allclose(cost_gradient(sol.vector, d, depth, r), [0.0, 0.0], atol=1e-9)
    # A true minimum: no nearby point fits better.
    base = float(np.sum((exact_ranges(d, sol.vector, depth) - r) ** 2))
    for angle in np.linspace(0.0, 2 * math.pi, 12, endpoint=False):
        nudged = sol.vector + 0.01 * np.array([math.cos(angle), math.sin(angle)])
        assert float(np.sum((exact_ranges(d, nudged, depth) - r) ** 2)) > base
    assert sol.residual_rms_m == pytest.approx(math.sqrt(base / 5), rel=1e-9)
    assert sol.residual_rms_m < 3 * sigma
    assert float(np.hypot(*(sol.vector - c_true))) < 5.0
    res = residuals(sol.vector[None], d[None], depth[None], r[None])
    h = cost_hessian(res)[0]
    np.testing.assert_allclose(np.reshape(sol.covariance, (2, 2)), sigma**2 * np.linalg.inv(h), rtol=1e-9)


def test_spurious_range_shows_in_the_residual() -> None:
    d = three_point_layout("fig46")
    d = np.vstack([d, [[-350.0, 50.0]]])
    r = exact_ranges(d, np.array([5.0, 5.0]), np.zeros(4))
    r[2] += 60.0  # a multipath range
    sol = multi_point_correction(d, r)
    assert sol.consistent  # the solver converged ...
    assert sol.residual_rms_m > 5.0  # ... to a fit that is metres off


def test_iteration_cap_reports_not_converged() -> None:
    rng = np.random.default_rng(11)
    d = three_point_layout("fig41")
    d = np.vstack([d, [[-350.0, 50.0]]])
    r = exact_ranges(d, np.array([5.0, 5.0]), np.zeros(4)) + rng.normal(0.0, 2.0, 4)
    capped = multi_point_correction(d, r, max_iterations=0)
    assert not capped.consistent
    assert capped.iterations == 0
    full = multi_point_correction(d, r)
    assert full.consistent
    assert full.iterations > 0
    assert full.residual_rms_m <= capped.residual_rms_m


def test_batch_matches_single_procedures() -> None:
    rng = np.random.default_rng(3)
    n = 16
    layout = three_point_layout("fig46")
    courses = rng.uniform(-math.pi, math.pi, n)
    d = np.stack([rotate(layout, t) for t in courses])
    c = rng.uniform(-100.0, 100.0, (n, 2))
    dz = rng.uniform(-30.0, 30.0, (n, 3))
    r = np.sqrt(np.sum((d - c[:, None, :]) ** 2, axis=-1) + dz**2)
    batch = solve_multi_point(d, r, dz)
    assert batch.correction.shape == (n, 2)
    np.testing.assert_allclose(batch.correction, c, atol=1e-9)
    assert np.all(batch.converged)
    np.testing.assert_allclose(batch.residual_rms_m, np.zeros(n), atol=1e-9)
    single = multi_point_correction(d[5], r[5], depths_m=dz[5])
    np.testing.assert_allclose(single.vector, batch.correction[5], atol=1e-12)


# --- bad geometry -----------------------------------------------------------------


@pytest.mark.parametrize("course", [0.0, 0.3, math.pi / 2, 2.0])
def test_collinear_tps_raise(course: float) -> None:
    line = rotate(np.array([[-100.0, -100.0], [0.0, 0.0], [100.0, 100.0], [250.0, 250.0]]), course)
    r = np.full(4, 150.0)
    with pytest.raises(GeometryError, match=r"TP1 .* TP4 .* are collinear .*move a test point off the line"):
        multi_point_correction(line, r)


def test_coincident_tps_raise() -> None:
    same = np.full((3, 2), 50.0)
    with pytest.raises(GeometryError, match=r"TP1 \(50\.000, 50\.000\), TP2 .* are collinear"):
        multi_point_correction(same, [10.0, 10.0, 10.0])


def test_check_not_collinear_names_the_bad_procedure() -> None:
    good = three_point_layout("fig41")
    bad = np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]])
    check_not_collinear(good)
    with pytest.raises(GeometryError, match=re.escape("TP1 (0.000, 0.000), TP2 (1.000, 2.000), TP3 (2.000, 4.000)")):
        check_not_collinear(np.stack([good, bad]))


@pytest.mark.parametrize("k", [1, 2])
def test_fewer_than_three_tps_raise(k: int) -> None:
    d = THESIS_LAYOUTS["fig46"].horizontal[:k]
    with pytest.raises(GeometryError, match=rf"multi-point needs at least 3 TPs, got {k}; use two-point"):
        multi_point_correction(d, np.full(k, 200.0))


# --- invalid input ----------------------------------------------------------------


def num(x: float) -> str:
    """A regex matching ``repr(x)`` of a plain float (never ``np.float64(...)``)."""
    return re.escape(repr(x))


D3 = three_point_layout("fig46")


@pytest.mark.parametrize(
    ("ranges", "depths", "where", "rng_value", "dz_value"),
    [
        ([200.0, -1.0, 200.0], [0.0, 0.0, 0.0], "TP2", -1.0, 0.0),
        ([math.nan, 200.0, 200.0], [0.0, 0.0, 0.0], "TP1", math.nan, 0.0),
        ([200.0, 200.0, math.inf], [0.0, 0.0, 0.0], "TP3", math.inf, 0.0),
        ([200.0, 200.0, 200.0], [0.0, 0.0, math.nan], "TP3", 200.0, math.nan),
    ],
)
def test_bad_range_or_depth_raises_message_error(
    ranges: list[float], depths: list[float], where: str, rng_value: float, dz_value: float
) -> None:
    pattern = rf"{where} \(.*\), range {num(rng_value)} m, depth {num(dz_value)} m: all must be finite, range >= 0"
    with pytest.raises(MessageError, match=pattern):
        multi_point_correction(D3, ranges, depths_m=depths)


def test_non_finite_position_raises_message_error() -> None:
    d = D3.copy()
    d[1, 0] = math.nan
    with pytest.raises(MessageError, match=rf"TP2 \({num(math.nan)}, {num(float(d[1, 1]))}\)"):
        multi_point_correction(d, [200.0, 200.0, 200.0])


def test_mismatched_counts_raise_message_error() -> None:
    with pytest.raises(MessageError, match=r"3 TPs, 2 ranges and 2 depths: give one range and one depth per TP"):
        multi_point_correction(D3, [200.0, 200.0])
    with pytest.raises(MessageError, match=r"3 TPs, 3 ranges and 2 depths"):
        multi_point_correction(D3, [200.0, 200.0, 200.0], depths_m=[0.0, 0.0])


def test_input_error_message_shows_plain_numbers() -> None:
    # Under NumPy 2, repr of a NumPy scalar reads "np.float64(-1.0)"; users gave -1.0.
    with pytest.raises(MessageError) as err:
        multi_point_correction([[0.0, 100.0], [0.0, -100.0], [-100.0, 0.0]], [200.0, -1.0, 200.0])
    assert str(err.value) == "TP2 (0.0, -100.0), range -1.0 m, depth 0.0 m: all must be finite, range >= 0"

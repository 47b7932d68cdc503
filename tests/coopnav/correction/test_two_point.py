"""Tests for coopnav.correction.two_point: the two-TP circle intersection."""

from __future__ import annotations

import logging
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import float_tolerance, range_dilution

from coopnav.correction import (
    THESIS_LAYOUTS,
    place_test_points,
    solve_two_point,
    two_point_correction,
)
from coopnav.correction.lsq import cost_hessian, residuals
from coopnav.errors import GeometryError, MessageError
from coopnav.frames import FloatArray, rotate

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

TWO_POINT_LAYOUTS = ["fig37", "fig38", "fig39", "fig40", "fig41", "fig42"]

COURSES = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False, allow_infinity=False)
DEPTHS = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
# Offsets up to 40 m. Every two-point layout has the LV at least 100 m from the line
# through its TPs, so an offset this small keeps the true correction on the LV's side
# of the baseline: the intersection nearer the zero prior is then the true one, the
# far one its mirror image (a point on the LV's side is always nearer its own image's
# original than the image).
MAX_OFFSET_M = 40.0
OFFSETS = st.builds(
    lambda r, a: (r * math.cos(a), r * math.sin(a)),
    st.floats(0.0, MAX_OFFSET_M),
    st.floats(-math.pi, math.pi),
)


def exact_ranges(d: FloatArray, c: FloatArray, dz: FloatArray) -> FloatArray:
    """Slant ranges ``sqrt(|d_i - c|^2 + dz_i^2)`` for TP positions ``d`` (K, 2)."""
    diff = d - c
    return np.asarray(np.sqrt(np.sum(diff * diff, axis=-1) + dz * dz))


#: Rounded operations on the longest path of the closed form: squares of the two ranges and the
#: baseline, their sum and halving, the along-baseline root and the rotation back (two each).
CLOSED_FORM_OPS = 16


def exact_tolerance(d: FloatArray, c: FloatArray, dz: FloatArray) -> float:
    """How far the closed form may land from ``c`` on exact ranges (m): its roundings on the
    geometry's scale (the largest TP coordinate plus the largest range), times the fix's
    dilution of precision (``tolerances.range_dilution``)."""
    scale = float(np.max(np.abs(d)) + np.max(exact_ranges(d, c, dz)))
    return float_tolerance(scale, CLOSED_FORM_OPS, range_dilution(d, c, dz))


def distance_from_line(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    """Perpendicular distance of ``p`` from the line through ``a`` and ``b``."""
    u = (b - a) / np.hypot(*(b - a))
    rel = p - a
    return abs(float(rel[0] * u[1] - rel[1] * u[0]))


def mirror(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Reflect ``p`` across the line through ``a`` and ``b``."""
    u = (b - a) / np.hypot(*(b - a))
    foot = a + float((p - a) @ u) * u
    return np.asarray(2.0 * foot - p)


def rotated_layout(name: str, course: float) -> FloatArray:
    """The layout's TPs relative to the LV for an LV on ``course`` (Eq. 12 at the origin)."""
    return place_test_points(THESIS_LAYOUTS[name].horizontal, (0.0, 0.0), course)


# --- recovery of a known offset ---------------------------------------------------


@pytest.mark.parametrize("name", TWO_POINT_LAYOUTS)
def test_layouts_keep_lv_well_off_the_baseline(name: str) -> None:
    d = THESIS_LAYOUTS[name].horizontal
    assert distance_from_line(np.zeros(2), d[0], d[1]) >= 100.0 > MAX_OFFSET_M


# Each example checks every layout with the same course and offset.


@SETTINGS
@given(course=COURSES, offset=OFFSETS)
def test_recovers_constant_offset(course: float, offset: tuple[float, float]) -> None:
    c = np.array(offset)
    for name in TWO_POINT_LAYOUTS:
        d = rotated_layout(name, course)
        r = exact_ranges(d, c, np.zeros(2))
        sol = two_point_correction(d[0], d[1], float(r[0]), float(r[1]))
        np.testing.assert_allclose(sol.vector, c, rtol=0.0, atol=exact_tolerance(d, c, np.zeros(2)), err_msg=name)
        assert sol.method == "two-point"
        assert sol.consistent, name
        assert sol.range_gap_m == 0.0, name
        assert sol.residual_rms_m < 1e-9, name
        assert sol.iterations == 0


@SETTINGS
@given(course=COURSES, offset=OFFSETS, dz1=DEPTHS, dz2=DEPTHS)
def test_recovers_constant_offset_with_depth_differences(
    course: float, offset: tuple[float, float], dz1: float, dz2: float
) -> None:
    c = np.array(offset)
    for name in TWO_POINT_LAYOUTS:
        d = rotated_layout(name, course)
        r = exact_ranges(d, c, np.array([dz1, dz2]))
        sol = two_point_correction(d[0], d[1], float(r[0]), float(r[1]), depth1_m=dz1, depth2_m=dz2)
        tol = exact_tolerance(d, c, np.array([dz1, dz2]))
        np.testing.assert_allclose(sol.vector, c, rtol=0.0, atol=tol, err_msg=name)
        assert sol.consistent, name
        assert sol.residual_rms_m < 1e-9, name


@SETTINGS
@given(course=COURSES, offset=OFFSETS)
def test_alternative_is_mirror_across_baseline(course: float, offset: tuple[float, float]) -> None:
    c = np.array(offset)
    for name in TWO_POINT_LAYOUTS:
        d = rotated_layout(name, course)
        r = exact_ranges(d, c, np.zeros(2))
        sol = two_point_correction(d[0], d[1], float(r[0]), float(r[1]))
        assert sol.alternative is not None, name
        alt = np.array(sol.alternative)
        np.testing.assert_allclose(alt, mirror(c, d[0], d[1]), atol=1e-9, err_msg=name)
        # The mirror point fits both ranges as well as the true one does ...
        np.testing.assert_allclose(exact_ranges(d, alt, np.zeros(2)), r, atol=1e-9, err_msg=name)
        # ... and lies on the far side of the baseline, at least 2 * (100 - 40) m away.
        assert float(np.hypot(*(alt - c))) >= 2 * (100.0 - MAX_OFFSET_M) - 1e-9, name


def test_known_example_fig41() -> None:
    # Fig. 41 with the LV heading north: TP1 (-200, 100), TP2 (-200, -100). An offset of
    # (10, -20): true ranges |(-210, 120)| and |(-210, -80)|.
    c = np.array([10.0, -20.0])
    d = THESIS_LAYOUTS["fig41"].horizontal
    r1, r2 = math.hypot(-210.0, 120.0), math.hypot(-210.0, -80.0)
    np.testing.assert_allclose(exact_ranges(d, c, np.zeros(2)), [r1, r2], rtol=1e-15)
    sol = two_point_correction(d[0], d[1], r1, r2)
    assert sol.north == pytest.approx(10.0, abs=1e-9)
    assert sol.east == pytest.approx(-20.0, abs=1e-9)
    assert sol.alternative == pytest.approx((-410.0, -20.0), abs=1e-9)


def test_prior_selects_the_nearer_intersection() -> None:
    d = THESIS_LAYOUTS["fig37"].horizontal
    c = np.array([5.0, 7.0])
    far = mirror(c, d[0], d[1])
    r = exact_ranges(d, c, np.zeros(2))
    near_zero = two_point_correction(d[0], d[1], float(r[0]), float(r[1]))
    np.testing.assert_allclose(near_zero.vector, c, atol=1e-9)
    near_far = two_point_correction(d[0], d[1], float(r[0]), float(r[1]), prior=far + 1.0)
    np.testing.assert_allclose(near_far.vector, far, atol=1e-9)
    assert near_far.alternative == pytest.approx(tuple(c), abs=1e-9)


def test_exact_solution_covariance_is_laplace_of_range_jacobian() -> None:
    d = THESIS_LAYOUTS["fig46"].horizontal
    c = np.array([3.0, -4.0])
    r = exact_ranges(d, c, np.zeros(2))
    sol = two_point_correction(d[0], d[1], float(r[0]), float(r[1]), range_sigma_m=2.0)
    g = (c - d) / r[:, None]  # unit range gradients
    expected = 4.0 * np.linalg.inv(g.T @ g)
    np.testing.assert_allclose(np.reshape(sol.covariance, (2, 2)), expected, rtol=1e-9)
    est = sol.as_estimate(12.0)
    assert est.t == 12.0
    np.testing.assert_allclose(est.offset, c, atol=1e-9)


# --- circles that do not intersect ------------------------------------------------

FIG41 = THESIS_LAYOUTS["fig41"].horizontal  # TP1 (-200, 100), TP2 (-200, -100): L = 200


@pytest.mark.parametrize(
    ("r1", "r2", "gap", "point", "f1", "f2"),
    [
        # Ranges too short: the circles lie apart, 200 - 50 - 60 = 90 m. The best fit is
        # 105 m from TP2 along the baseline; both ranges predicted 45 m too long.
        (50.0, 60.0, 90.0, (-200.0, 5.0), 45.0, 45.0),
        # TP1's circle inside TP2's: 350 - 50 - 200 = 100 m. Best fit beyond TP1.
        (50.0, 350.0, 100.0, (-200.0, 200.0), 50.0, -50.0),
        # TP2's circle inside TP1's: best fit beyond TP2.
        (350.0, 50.0, 100.0, (-200.0, -200.0), -50.0, 50.0),
    ],
)
def test_non_intersecting_known_cases(
    r1: float, r2: float, gap: float, point: tuple[float, float], f1: float, f2: float
) -> None:
    sol = two_point_correction(FIG41[0], FIG41[1], r1, r2)
    assert not sol.consistent
    assert sol.range_gap_m == pytest.approx(gap, abs=1e-9)
    assert (sol.north, sol.east) == pytest.approx(point, abs=1e-9)
    assert sol.alternative is None
    pred = exact_ranges(FIG41, sol.vector, np.zeros(2))
    np.testing.assert_allclose(pred - [r1, r2], [f1, f2], atol=1e-9)
    assert sol.residual_rms_m == pytest.approx(gap / 2.0, abs=1e-9)
    cov = np.reshape(sol.covariance, (2, 2))
    assert np.all(np.isfinite(cov))
    assert float(np.min(np.linalg.eigvalsh(cov))) > 0.0


NON_INTERSECTING_KINDS = ["apart", "tp1_inside", "tp2_inside"]


@pytest.mark.parametrize("kind", NON_INTERSECTING_KINDS)
@SETTINGS
@given(course=COURSES, data=st.data())
def test_non_intersecting_best_fit(kind: str, course: float, data: st.DataObject) -> None:
    small = data.draw(st.floats(0.0, 150.0), label="small")
    inside_gap = data.draw(st.floats(0.5, 200.0), label="gap")
    # Apart, the gap is a share of the baseline: an absolute one as long as the baseline gave a
    # range of -3e-14 m on a turned layout (its length one rounding short of 200 m).
    apart_gap = data.draw(st.floats(0.0025, 0.9975), label="apart_gap")
    share = data.draw(st.floats(0.0, 1.0), label="share")
    for name in ("fig37", "fig41", "fig42"):
        d = rotated_layout(name, course)
        length = float(np.hypot(*(d[0] - d[1])))
        gap = apart_gap * length if kind == "apart" else inside_gap
        if kind == "apart":
            # r1 + r2 = L - gap: the circles lie apart along the baseline.
            r1, r2 = share * (length - gap), (1.0 - share) * (length - gap)
        elif kind == "tp1_inside":
            r1, r2 = small, small + length + gap
        else:
            r1, r2 = small + length + gap, small
        sol = two_point_correction(d[0], d[1], r1, r2, range_sigma_m=0.5)
        c = sol.vector
        assert np.all(np.isfinite(c)), name
        assert not sol.consistent, name
        assert sol.alternative is None, name
        assert sol.range_gap_m == pytest.approx(gap, abs=1e-9), name
        # On the line through the TPs.
        assert distance_from_line(c, d[0], d[1]) < 1e-9, name
        f = exact_ranges(d, c, np.zeros(2)) - np.array([r1, r2])
        if kind == "apart":
            # Both ranges predicted too long by half the gap.
            np.testing.assert_allclose(f, [gap / 2, gap / 2], atol=1e-9, err_msg=name)
        else:
            # Equal and opposite residuals, each half the gap.
            assert f[0] == pytest.approx(-f[1], abs=1e-9), name
            assert abs(f[0]) == pytest.approx(gap / 2, abs=1e-9), name
        # gap^2 / 2 is a lower bound of the squared residuals anywhere (triangle
        # inequality), so reaching it makes this the least-squares solution.
        assert float(np.sum(f * f)) == pytest.approx(gap * gap / 2, rel=1e-9, abs=1e-9), name
        cov = np.reshape(sol.covariance, (2, 2))
        assert np.all(np.isfinite(cov)), name
        assert float(np.min(np.linalg.eigvalsh(cov))) > 0.0, name


def test_spurious_short_slant_range_adds_its_shortfall_to_the_gap() -> None:
    # At TP1 the FV is 10 m deeper but the slant range is 5 m: 5 m short of any
    # horizontal solution, projected to a horizontal range of 0. At TP2 the range is
    # 100 m over the 200 m baseline, so the circles also miss by 100 m.
    sol = two_point_correction(FIG41[0], FIG41[1], 5.0, 100.0, depth1_m=10.0)
    assert not sol.consistent
    assert sol.range_gap_m == pytest.approx(105.0, abs=1e-9)
    assert np.all(np.isfinite(sol.vector))
    assert (sol.north, sol.east) == pytest.approx((-200.0, 50.0), abs=1e-9)


def test_tangent_circles_have_unbounded_covariance() -> None:
    sol = two_point_correction(FIG41[0], FIG41[1], 100.0, 100.0)
    assert sol.consistent
    assert sol.range_gap_m == 0.0
    assert (sol.north, sol.east) == pytest.approx((-200.0, 0.0), abs=1e-9)
    assert sol.alternative == pytest.approx((-200.0, 0.0), abs=1e-9)
    assert all(math.isinf(v) for v in sol.covariance)
    with pytest.raises(GeometryError, match=r"\(-200\.000, 0\.000\) has an unbounded covariance"):
        sol.as_estimate(0.0)


def test_reports_observability_of_the_baseline(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING, logger="coopnav")
    d = THESIS_LAYOUTS["fig46"].horizontal
    r = exact_ranges(d, np.array([1.0, 2.0]), np.zeros(2))
    good = two_point_correction(d[0], d[1], float(r[0]), float(r[1]))
    assert good.observability is not None
    assert good.observability.optimal
    assert good.observability.distance_ratio == pytest.approx(1.0)
    assert caplog.records == []
    # The same baseline 10 m behind the LV: far too close, logged with its numbers.
    near = np.array([[-10.0, 100.0], [-10.0, -100.0]])
    r = exact_ranges(near, np.array([1.0, 2.0]), np.zeros(2))
    bad = two_point_correction(near[0], near[1], float(r[0]), float(r[1]))
    assert bad.observability is not None
    assert not bad.observability.optimal
    assert bad.observability.distance_m == pytest.approx(10.0)
    np.testing.assert_allclose(bad.vector, [1.0, 2.0], atol=1e-9)
    assert "LV 10.0 m from a 200.0 m baseline (ratio 0.05" in caplog.text


# --- invalid input ----------------------------------------------------------------


def test_zero_length_baseline_raises() -> None:
    with pytest.raises(GeometryError, match=r"TP1 \(10\.000, 20\.000\) and TP2 .*zero-length"):
        two_point_correction((10.0, 20.0), (10.0, 20.0), 50.0, 60.0)


def test_near_zero_length_baseline_raises() -> None:
    with pytest.raises(GeometryError, match=r"TP1 .* are 1e-09 m apart: a zero-length baseline"):
        two_point_correction((-100.0, 0.0), (-100.0, 1e-9), 100.0, 100.0)


def num(x: float) -> str:
    """A regex matching ``repr(x)`` of a plain float (never ``np.float64(...)``)."""
    return re.escape(repr(x))


@pytest.mark.parametrize(
    ("r1", "r2", "where", "value"),
    [
        (-1.0, 100.0, "TP1", -1.0),
        (100.0, -0.5, "TP2", -0.5),
        (math.nan, 100.0, "TP1", math.nan),
        (100.0, math.nan, "TP2", math.nan),
        (math.inf, 100.0, "TP1", math.inf),
    ],
)
def test_bad_range_raises_message_error(r1: float, r2: float, where: str, value: float) -> None:
    pattern = rf"range at {where} = {num(value)} m: a range must be finite and >= 0"
    with pytest.raises(MessageError, match=pattern):
        two_point_correction(FIG41[0], FIG41[1], r1, r2)


def test_non_finite_position_or_depth_raises_message_error() -> None:
    pattern = rf"TP2 relative position \({num(math.nan)}, {num(0.0)}\) is not finite"
    with pytest.raises(MessageError, match=pattern):
        two_point_correction((0.0, 0.0), (math.nan, 0.0), 100.0, 100.0)
    with pytest.raises(MessageError, match=rf"depth difference at TP1 = {num(math.nan)} m is not finite"):
        two_point_correction(FIG41[0], FIG41[1], 250.0, 250.0, depth1_m=math.nan)


def test_input_error_messages_show_plain_numbers() -> None:
    # Messages are shown to users as one line (coopnav.errors); under NumPy 2 a repr of a
    # NumPy scalar reads "np.float64(-1.0)" rather than the value the user gave, -1.0.
    with pytest.raises(MessageError) as bad_range:
        two_point_correction(FIG41[0], FIG41[1], -1.0, 100.0)
    with pytest.raises(MessageError) as bad_point:
        two_point_correction((0.0, 0.0), (math.nan, 0.0), 100.0, 100.0)
    assert str(bad_range.value) == "range at TP1 = -1.0 m: a range must be finite and >= 0"
    assert str(bad_point.value) == "TP2 relative position (nan, 0.0) is not finite"


# --- batch solver -----------------------------------------------------------------


def test_batch_matches_single_procedures() -> None:
    rng = np.random.default_rng(20240601)
    n = 64
    courses = rng.uniform(-math.pi, math.pi, n)
    layout = THESIS_LAYOUTS["fig46"].horizontal
    d = np.stack([rotate(layout, t) for t in courses])  # (n, 2, 2)
    c = rng.uniform(-25.0, 25.0, (n, 2))
    dz = rng.uniform(-20.0, 20.0, (n, 2))
    r = np.sqrt(np.sum((d - c[:, None, :]) ** 2, axis=-1) + dz**2)
    batch = solve_two_point(d[:, 0], d[:, 1], r[:, 0], r[:, 1], dz[:, 0], dz[:, 1])
    assert batch.correction.shape == (n, 2)
    assert batch.alternative.shape == (n, 2)
    assert batch.intersects.shape == (n,)
    np.testing.assert_allclose(batch.correction, c, atol=1e-9)
    assert np.all(batch.intersects)
    np.testing.assert_array_equal(batch.gap_m, np.zeros(n))
    for i in range(0, n, 8):
        one = two_point_correction(
            d[i, 0], d[i, 1], float(r[i, 0]), float(r[i, 1]),
            depth1_m=float(dz[i, 0]), depth2_m=float(dz[i, 1]),
        )  # fmt: skip
        np.testing.assert_allclose(one.vector, batch.correction[i], atol=1e-12)
        assert one.alternative == pytest.approx(tuple(batch.alternative[i]), abs=1e-12)


def test_batch_mixes_intersecting_and_missing_circles() -> None:
    d1 = np.tile(FIG41[0], (3, 1))
    d2 = np.tile(FIG41[1], (3, 1))
    r_exact = exact_ranges(FIG41, np.array([10.0, -20.0]), np.zeros(2))
    r1 = np.array([r_exact[0], 50.0, 50.0])
    r2 = np.array([r_exact[1], 60.0, 350.0])
    batch = solve_two_point(d1, d2, r1, r2)
    np.testing.assert_array_equal(batch.intersects, [True, False, False])
    np.testing.assert_allclose(batch.gap_m, [0.0, 90.0, 100.0], atol=1e-9)
    np.testing.assert_allclose(batch.correction, [[10.0, -20.0], [-200.0, 5.0], [-200.0, 200.0]], atol=1e-9)
    np.testing.assert_allclose(batch.alternative, [[-410.0, -20.0], [-200.0, 5.0], [-200.0, 200.0]], atol=1e-9)


def test_batch_zero_length_names_the_offending_procedure() -> None:
    d1 = np.array([[0.0, 100.0], [5.0, 5.0]])
    d2 = np.array([[0.0, -100.0], [5.0, 5.0]])
    with pytest.raises(GeometryError, match=r"TP1 \(5\.000, 5\.000\) and TP2 \(5\.000, 5\.000\)"):
        solve_two_point(d1, d2, [120.0, 10.0], [120.0, 10.0])


def test_non_intersecting_solution_is_a_cost_minimum() -> None:
    # The Hessian at the best fit is positive definite: a strict local minimum whose
    # curvature across the baseline comes from the non-zero residuals alone.
    sol = two_point_correction(FIG41[0], FIG41[1], 50.0, 60.0)
    res = residuals(sol.vector[None], FIG41[None], 0.0, np.array([[50.0, 60.0]]))
    grad = np.einsum("rki,rk->ri", res.jac, res.f)[0]
    np.testing.assert_allclose(grad, [0.0, 0.0], atol=1e-9)
    h = cost_hessian(res)[0]
    # Along the baseline (east) J^T J = 2; across it f/r summed: 45/95 + 45/105.
    np.testing.assert_allclose(h, [[45.0 / 95.0 + 45.0 / 105.0, 0.0], [0.0, 2.0]], atol=1e-12)

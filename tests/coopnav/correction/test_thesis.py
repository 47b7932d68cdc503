"""Tests for coopnav.correction.thesis: the thesis's per-figure equations (Eqs. 15-23)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.correction import (
    THESIS_LAYOUTS,
    auto_transit_time,
    place_test_points,
    relative_test_point,
    thesis_two_point_correction,
    two_point_correction,
)
from coopnav.correction.thesis import FIGURE_BRANCH
from coopnav.errors import GeometryError
from coopnav.frames import FloatArray, left_normal, unit_vector

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

FIGURES = {f"fig{n}": n for n in (37, 38, 39, 40, 41, 42)}

COURSES = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False, allow_infinity=False)
# |c| <= 40 m: every layout has the LV at least 100 m from its baseline, so the true
# correction stays on the LV's side and both methods must pick it (see test_two_point).
MAX_OFFSET_M = 40.0
OFFSETS = st.builds(
    lambda r, a: (r * math.cos(a), r * math.sin(a)),
    st.floats(0.0, MAX_OFFSET_M),
    st.floats(-math.pi, math.pi),
)
DEPTH = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)


def horizontal(d: FloatArray, c: FloatArray) -> FloatArray:
    """Horizontal ranges ``|d_i - c|``."""
    return np.asarray(np.hypot(*(d - c).T))


def lv_side(d1: FloatArray, d2: FloatArray) -> float:
    """Positive when the LV (origin) lies to port of (counter-clockwise of) TP2->TP1."""
    u = (d1 - d2) / np.hypot(*(d1 - d2))
    return float((np.zeros(2) - d2) @ left_normal(u))


# --- the branch table -------------------------------------------------------------


@pytest.mark.parametrize(("name", "figure"), FIGURES.items())
@pytest.mark.parametrize("course", [0.0, 0.9, -2.5, math.pi])
def test_figure_branch_matches_the_side_of_the_lv(name: str, figure: int, course: float) -> None:
    # Eqs. 18-19 for an LV counter-clockwise (to port) of TP2->TP1, Eqs. 20-21 clockwise.
    # A rotation of the layout by the LV's course keeps that side.
    d = place_test_points(THESIS_LAYOUTS[name].horizontal, (0.0, 0.0), course)
    side = lv_side(d[0], d[1])
    assert abs(side) >= 100.0 - 1e-9
    assert FIGURE_BRANCH[figure] == ("eq19" if side > 0 else "eq21")


def test_figure_branch_table() -> None:
    assert FIGURE_BRANCH == {37: "eq19", 38: "eq21", 39: "eq21", 40: "eq19", 41: "eq19", 42: "eq21"}


# --- equivalence with the circle intersection --------------------------------------


# Each example checks every layout with the same course and offset.


@SETTINGS
@given(course=COURSES, offset=OFFSETS)
def test_equals_two_point_correction_for_any_course(course: float, offset: tuple[float, float]) -> None:
    c = np.array(offset)
    for name, figure in FIGURES.items():
        d = place_test_points(THESIS_LAYOUTS[name].horizontal, (0.0, 0.0), course)
        r1, r2 = (float(v) for v in horizontal(d, c))
        thesis = thesis_two_point_correction(d[0], d[1], r1, r2, figure)
        ours = two_point_correction(d[0], d[1], r1, r2)
        assert thesis.shape == (2,)
        np.testing.assert_allclose(thesis, ours.vector, rtol=0.0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(thesis, c, rtol=0.0, atol=1e-9, err_msg=name)


@SETTINGS
@given(course=COURSES, offset=OFFSETS, dz1=DEPTH, dz2=DEPTH)
def test_equals_two_point_correction_with_depths(
    course: float, offset: tuple[float, float], dz1: float, dz2: float
) -> None:
    # The thesis takes horizontal ranges; two_point_correction projects slant ranges itself.
    c = np.array(offset)
    for name, figure in FIGURES.items():
        d = place_test_points(THESIS_LAYOUTS[name].horizontal, (0.0, 0.0), course)
        h = horizontal(d, c)
        s1, s2 = math.hypot(h[0], dz1), math.hypot(h[1], dz2)
        thesis = thesis_two_point_correction(d[0], d[1], float(h[0]), float(h[1]), figure)
        ours = two_point_correction(d[0], d[1], s1, s2, depth1_m=dz1, depth2_m=dz2)
        np.testing.assert_allclose(thesis, ours.vector, rtol=0.0, atol=1e-9, err_msg=name)


@pytest.mark.parametrize(("name", "figure"), FIGURES.items())
def test_wrong_figure_gives_the_mirror_solution(name: str, figure: int) -> None:
    # The branch is what picks the side of the baseline: the other branch returns the
    # mirror intersection, which is two_point_correction's `alternative`.
    wrong = next(f for f, b in FIGURE_BRANCH.items() if b != FIGURE_BRANCH[figure])
    d = place_test_points(THESIS_LAYOUTS[name].horizontal, (0.0, 0.0), 0.6)
    c = np.array([8.0, -13.0])
    r1, r2 = (float(v) for v in horizontal(d, c))
    ours = two_point_correction(d[0], d[1], r1, r2)
    assert ours.alternative is not None
    mirrored = thesis_two_point_correction(d[0], d[1], r1, r2, wrong)
    np.testing.assert_allclose(mirrored, ours.alternative, atol=1e-9)
    assert float(np.hypot(*(mirrored - c))) > 100.0


def test_known_example_fig41() -> None:
    d = THESIS_LAYOUTS["fig41"].horizontal
    r1, r2 = math.hypot(-210.0, 120.0), math.hypot(-210.0, -80.0)  # c = (10, -20)
    np.testing.assert_allclose(thesis_two_point_correction(d[0], d[1], r1, r2, 41), [10.0, -20.0], atol=1e-9)
    np.testing.assert_allclose(
        thesis_two_point_correction(d[0], d[1], r1, r2, 41, printed_sign=True), [-10.0, 20.0], atol=1e-9
    )


# --- the sign of Eq. 23, against a simulated procedure with known truth -------------


class Procedure(NamedTuple):
    """What the FV records during a two-TP procedure, and the truth afterwards."""

    d1: FloatArray
    d2: FloatArray
    r1: float
    r2: float
    lv_est_after: FloatArray
    fv_est_after: FloatArray
    true_relative_after: FloatArray


def simulate(layout: FloatArray, course: float, e_lv: FloatArray, e_fv: FloatArray) -> Procedure:
    """Run the procedure with constant DR errors (estimate = truth + error).

    The LV runs a straight line at 1.5 m/s; at each TP time the FV has flown, by its own
    DR, to the TP placed from the LV's report (Eqs. 12-13), records its position relative
    to that report (Eq. 14) and measures the true range.
    """
    speed = 1.5
    start = np.array([1234.0, -567.0])
    heading = unit_vector(course)

    def lv_true(t: float) -> FloatArray:
        return np.asarray(start + speed * t * heading)

    t1 = 60.0
    t2 = t1 + auto_transit_time(layout[0], layout[1], speed)
    rel: list[FloatArray] = []
    ranges: list[float] = []
    for i, t in enumerate((t1, t2)):
        lv_est = lv_true(t) + e_lv
        tp = place_test_points(layout[i : i + 1], lv_est, course)[0]
        fv_est = tp
        fv_true = fv_est - e_fv
        rel.append(relative_test_point(fv_est, lv_est))
        ranges.append(float(np.hypot(*(fv_true - lv_true(t)))))
    t3 = t2 + 100.0
    fv_true_after = lv_true(t3) + np.array([-150.0, 30.0])
    return Procedure(
        d1=rel[0],
        d2=rel[1],
        r1=ranges[0],
        r2=ranges[1],
        lv_est_after=lv_true(t3) + e_lv,
        fv_est_after=fv_true_after + e_fv,
        true_relative_after=lv_true(t3) - fv_true_after,
    )


def relative_error(proc: Procedure, correction: FloatArray) -> float:
    """Error of the FV's view of the LV after adding ``correction`` to its report (Eq. 24)."""
    estimated = proc.lv_est_after + correction - proc.fv_est_after
    return float(np.hypot(*(estimated - proc.true_relative_after)))


ERRORS = st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0))


@SETTINGS
@given(course=COURSES, e_lv=ERRORS, e_fv=ERRORS)
def test_printed_eq23_sign_doubles_the_error(
    course: float, e_lv: tuple[float, float], e_fv: tuple[float, float]
) -> None:
    # Each error component is within 20 m, so |e_lv - e_fv| <= 40 sqrt(2) = 56.6 m: still
    # inside the 100 m from the LV to every baseline, so the true side is the nearer one.
    rel_dr_error = float(np.hypot(*(np.array(e_lv) - np.array(e_fv))))
    for name, figure in FIGURES.items():
        proc = simulate(THESIS_LAYOUTS[name].horizontal, course, np.array(e_lv), np.array(e_fv))
        assert relative_error(proc, np.zeros(2)) == pytest.approx(rel_dr_error, abs=1e-9), name
        matlab = thesis_two_point_correction(proc.d1, proc.d2, proc.r1, proc.r2, figure)
        printed = thesis_two_point_correction(proc.d1, proc.d2, proc.r1, proc.r2, figure, printed_sign=True)
        ours = two_point_correction(proc.d1, proc.d2, proc.r1, proc.r2)
        np.testing.assert_allclose(printed, -matlab, atol=1e-12, err_msg=name)
        assert relative_error(proc, matlab) == pytest.approx(0.0, abs=1e-9), name
        assert relative_error(proc, ours.vector) == pytest.approx(0.0, abs=1e-9), name
        assert relative_error(proc, printed) == pytest.approx(2.0 * rel_dr_error, abs=1e-9), name


# --- errors -----------------------------------------------------------------------


@pytest.mark.parametrize("figure", [0, 36, 43, 46])
def test_unknown_figure_raises(figure: int) -> None:
    d = THESIS_LAYOUTS["fig46"].horizontal
    with pytest.raises(GeometryError, match=rf"figure={figure}: the thesis's two-point layouts are Figs\. 37-42"):
        thesis_two_point_correction(d[0], d[1], 200.0, 200.0, figure)


def test_coincident_tps_raise() -> None:
    with pytest.raises(GeometryError, match=r"TP1 .* and TP2 .* coincide"):
        thesis_two_point_correction((5.0, 5.0), (5.0, 5.0), 10.0, 10.0, 37)


def test_coincident_tps_message_shows_plain_numbers() -> None:
    # Under NumPy 2 the tuple of NumPy scalars prints as (np.float64(5.0), np.float64(-3.0)).
    with pytest.raises(GeometryError) as err:
        thesis_two_point_correction((5.0, -3.0), (5.0, -3.0), 10.0, 10.0, 37)
    assert str(err.value) == "TP1 (5.0, -3.0) and TP2 (5.0, -3.0) coincide"


@pytest.mark.parametrize(("r1", "r2"), [(50.0, 60.0), (50.0, 350.0), (350.0, 50.0)])
def test_non_intersecting_ranges_raise(r1: float, r2: float) -> None:
    d = THESIS_LAYOUTS["fig41"].horizontal
    with pytest.raises(
        GeometryError, match=rf"ranges {r1:.3f} m and {r2:.3f} m do not intersect over a 200\.000 m baseline"
    ):
        thesis_two_point_correction(d[0], d[1], r1, r2, 41)

"""Tests for coopnav.correction.testpoints: layouts, placement, transit time, observability."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.correction import (
    THESIS_LAYOUTS,
    TestPointLayout,
    auto_transit_time,
    check_observability,
    place_test_points,
    relative_test_point,
)
from coopnav.correction.testpoints import TURN_MARGIN
from coopnav.errors import ConfigError
from coopnav.frames import rotate

SETTINGS = settings(max_examples=200, deadline=None, derandomize=True, database=None)

LOGGER = "coopnav.correction.testpoints"


# --- TestPointLayout --------------------------------------------------------------


def test_layout_fields_and_views() -> None:
    layout = TestPointLayout(((-200.0, 100.0, 5.0), (-200.0, -100.0, -2.0)), "mine")
    np.testing.assert_array_equal(layout.horizontal, [[-200.0, 100.0], [-200.0, -100.0]])
    np.testing.assert_array_equal(layout.depths, [5.0, -2.0])
    assert layout.horizontal.shape == (2, 2)
    assert layout.name == "mine"
    assert TestPointLayout(((0.0, 1.0, 0.0), (1.0, 0.0, 0.0))).name == "custom"


def test_layout_from_pairs_fills_zero_depth() -> None:
    layout = TestPointLayout.from_pairs([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], name="three")
    assert layout.points == ((1.0, 2.0, 0.0), (3.0, 4.0, 0.0), (5.0, 6.0, 0.0))
    assert layout.name == "three"
    with_depth = TestPointLayout.from_pairs([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    np.testing.assert_array_equal(with_depth.depths, [3.0, 6.0])
    assert all(isinstance(v, float) for p in with_depth.points for v in p)


@pytest.mark.parametrize("points", [(), ((1.0, 2.0, 0.0),)])
def test_layout_rejects_fewer_than_two_points(points: tuple[tuple[float, float, float], ...]) -> None:
    with pytest.raises(ConfigError, match=r"need at least 2 TPs"):
        TestPointLayout(points)


@pytest.mark.parametrize(
    ("points", "pattern"),
    [
        (((0.0, 0.0, 0.0), (math.nan, 1.0, 0.0)), r"TP2=\(nan, 1\.0, 0\.0\) must be three finite"),
        (((math.inf, 0.0, 0.0), (1.0, 1.0, 0.0)), r"TP1=\(inf, 0\.0, 0\.0\) must be three finite"),
        (((0.0, 0.0, 0.0), (1.0, 1.0, math.nan)), r"TP2=\(1\.0, 1\.0, nan\)"),
    ],
)
def test_layout_rejects_non_finite(points: tuple[tuple[float, float, float], ...], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        TestPointLayout(points)


def test_layout_rejects_wrong_arity() -> None:
    bad = ((0.0, 0.0, 0.0), (1.0, 2.0))
    with pytest.raises(ConfigError, match=r"TP2=\(1\.0, 2\.0\) must be three finite numbers"):
        TestPointLayout(bad)  # type: ignore[arg-type]


def test_layout_from_pairs_rejects_nan() -> None:
    with pytest.raises(ConfigError, match=r"TP1=\(nan, 0\.0, 0\.0\)"):
        TestPointLayout.from_pairs([[math.nan, 0.0], [1.0, 1.0]])


def test_thesis_layouts_shapes() -> None:
    assert set(THESIS_LAYOUTS) == {f"fig{n}" for n in (37, 38, 39, 40, 41, 42, 46)}
    for name, layout in THESIS_LAYOUTS.items():
        assert layout.name == name
        assert layout.horizontal.shape == (2, 2)
        np.testing.assert_array_equal(layout.depths, [0.0, 0.0])
        baseline = float(np.hypot(*(layout.horizontal[0] - layout.horizontal[1])))
        assert baseline == 200.0
    # Fig. 46: a 200 m baseline 200 m behind the LV, TP1 to starboard.
    np.testing.assert_array_equal(THESIS_LAYOUTS["fig46"].horizontal, [[-200, 100], [-200, -100]])


# --- place_test_points (Eqs. 12-13) -----------------------------------------------


def test_place_test_points_course_east() -> None:
    # LV heading east (course pi/2) at (10, 20). The TP 200 m behind and 100 m to
    # starboard: behind an east-heading LV is west (east -200), its starboard is south
    # (north -100), so the TP lands at (10 - 100, 20 - 200).
    placed = place_test_points([[-200.0, 100.0]], [10.0, 20.0], math.pi / 2)
    assert placed.shape == (1, 2)
    np.testing.assert_allclose(placed, [[-90.0, -180.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("course", "expected"),
    [
        (0.0, [[-190.0, 120.0], [-190.0, -80.0]]),  # heading north: no rotation
        (math.pi, [[210.0, -80.0], [210.0, 120.0]]),  # heading south: behind is north
        (-math.pi / 2, [[110.0, 220.0], [-90.0, 220.0]]),  # heading west: behind is east
    ],
)
def test_place_fig46_for_cardinal_courses(course: float, expected: list[list[float]]) -> None:
    placed = place_test_points(THESIS_LAYOUTS["fig46"].horizontal, [10.0, 20.0], course)
    np.testing.assert_allclose(placed, expected, atol=1e-12)


@SETTINGS
@given(
    st.floats(-1e4, 1e4),
    st.floats(-1e4, 1e4),
    st.floats(-10.0, 10.0),
)
def test_place_is_rotate_then_translate(north: float, east: float, course: float) -> None:
    layout = np.array([[-200.0, 100.0], [50.0, -30.0], [0.0, 0.0]])
    placed = place_test_points(layout, [north, east], course)
    expected = np.array([north, east]) + rotate(layout, course)
    np.testing.assert_allclose(placed, expected, atol=1e-9)
    # Rigid motion: inter-TP distances are preserved, the LV-frame origin lands on the LV.
    np.testing.assert_allclose(placed[2], [north, east], atol=1e-9)
    np.testing.assert_allclose(np.hypot(*(placed[0] - placed[1])), np.hypot(*(layout[0] - layout[1])), rtol=1e-12)


def test_place_test_points_batches_over_lv_poses() -> None:
    layout = THESIS_LAYOUTS["fig41"].horizontal
    positions = np.array([[0.0, 0.0], [10.0, 20.0], [-5.0, 7.0]])
    courses = np.array([0.0, math.pi / 2, 1.0])
    placed = place_test_points(layout, positions, courses)
    assert placed.shape == (3, 2, 2)
    for i in range(3):
        np.testing.assert_allclose(placed[i], place_test_points(layout, positions[i], courses[i]), atol=1e-12)


def test_relative_test_point_is_fv_minus_lv() -> None:
    d = relative_test_point([105.0, -40.0], [100.0, 10.0])
    np.testing.assert_array_equal(d, [5.0, -50.0])
    batch = relative_test_point([[1.0, 2.0], [3.0, 4.0]], [1.0, 1.0])
    np.testing.assert_array_equal(batch, [[0.0, 1.0], [2.0, 3.0]])


# --- auto_transit_time ------------------------------------------------------------


def test_auto_transit_time_fig46() -> None:
    tp1, tp2 = THESIS_LAYOUTS["fig46"].horizontal
    assert TURN_MARGIN == 1.05
    assert auto_transit_time(tp1, tp2, 1.5) == pytest.approx(200.0 / 1.5 * 1.05)
    assert auto_transit_time(tp1, tp2, 1.5) == pytest.approx(140.0)


def test_auto_transit_time_uses_l1_distance() -> None:
    # Diagonal leg (300 north, 400 east): L1 700 m, not the Euclidean 500 m.
    assert auto_transit_time([0.0, 0.0], [300.0, -400.0], 2.0) == pytest.approx(700 / 2 * 1.05)
    assert auto_transit_time([5.0, 5.0], [5.0, 5.0], 1.0) == 0.0


@pytest.mark.parametrize("speed", [0.0, -1.5, math.nan])
def test_auto_transit_time_rejects_non_positive_speed(speed: float) -> None:
    with pytest.raises(ConfigError, match=rf"speed={speed!r} m/s: .* needs a speed > 0"):
        auto_transit_time([0.0, 0.0], [1.0, 1.0], speed)


# --- check_observability ----------------------------------------------------------


def test_observability_fig46_is_optimal(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING, logger=LOGGER)
    tp1, tp2 = THESIS_LAYOUTS["fig46"].horizontal
    report = check_observability(tp1, tp2)
    assert report.baseline_m == pytest.approx(200.0)
    assert report.distance_m == pytest.approx(200.0)
    assert report.along_m == pytest.approx(0.0)
    assert report.distance_ratio == pytest.approx(1.0)
    assert report.optimal
    assert caplog.records == []


@pytest.mark.parametrize(("distance", "ratio_text"), [(10.0, "ratio 0.05"), (1000.0, "ratio 5.00")])
def test_observability_too_near_or_far_warns(
    caplog: pytest.LogCaptureFixture, distance: float, ratio_text: str
) -> None:
    caplog.set_level(logging.WARNING, logger=LOGGER)
    report = check_observability([-distance, 100.0], [-distance, -100.0])
    assert report.baseline_m == pytest.approx(200.0)
    assert report.distance_m == pytest.approx(distance)
    assert report.distance_ratio == pytest.approx(distance / 200.0)
    assert not report.optimal
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    message = warnings[0].getMessage()
    assert warnings[0].name == LOGGER
    assert f"LV {distance:.1f} m from a 200.0 m baseline" in message
    assert ratio_text in message
    assert "optimal 0.25-1.00" in message


def test_observability_along_track_outside_baseline(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING, logger=LOGGER)
    # Distance ratio 0.5 is fine, but the LV is 250 m along from the midpoint of a 200 m
    # baseline: outside the optimal rectangle.
    report = check_observability([-100.0, 150.0], [-100.0, 350.0], lv=(0.0, 0.0))
    assert report.distance_ratio == pytest.approx(0.5)
    assert abs(report.along_m) == pytest.approx(250.0)
    assert not report.optimal
    assert "250.0 m along it from its midpoint (optimal within 100.0 m)" in caplog.text


@pytest.mark.parametrize(("distance", "optimal"), [(49.0, False), (50.0, True), (200.0, True)])
def test_observability_ratio_bounds_inclusive(distance: float, optimal: bool) -> None:
    report = check_observability([distance, -100.0], [distance, 100.0])
    assert report.distance_ratio == pytest.approx(distance / 200.0)
    assert report.optimal is optimal


def test_observability_uses_lv_position() -> None:
    # Same geometry as fig46, translated: the LV at (1000, -500).
    report = check_observability([800.0, -400.0], [800.0, -600.0], lv=(1000.0, -500.0))
    assert report.distance_m == pytest.approx(200.0)
    assert report.optimal


def test_observability_zero_baseline_is_not_optimal(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING, logger=LOGGER)
    report = check_observability([30.0, 40.0], [30.0, 40.0])
    assert report.baseline_m == 0.0
    assert report.distance_m == pytest.approx(50.0)
    assert report.distance_ratio == math.inf
    assert not report.optimal
    assert len(caplog.records) == 1

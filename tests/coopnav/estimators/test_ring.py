"""Tests for coopnav.estimators.ring: the range ring's bend widens a covariance too long for it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopnav.estimators.ring import RingRadii, ring_widened
from coopnav.frames import FloatArray


def turned(cov: FloatArray, angle: float) -> FloatArray:
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(rot @ cov @ rot.T)


def test_a_short_ellipse_is_left_alone() -> None:
    cov = np.diag([0.01, 4.0])  # 2 m along a 116 m ring: sagitta 4 / 232 = 1.7 cm < 10 cm
    out, bent = ring_widened(cov, 116.0)
    assert not bent
    np.testing.assert_array_equal(out, cov)


def test_a_long_ellipse_is_widened_across_by_the_bend() -> None:
    major, minor, r = 90.0**2, 0.1**2, 116.0
    out, bent = ring_widened(np.diag([minor, major]), r)
    assert bent
    # Across the ring (the minor axis): the bend of a sqrt(2)-sigma arc, major / r, as a sigma.
    assert out[0, 0] == pytest.approx(minor + (major / r) ** 2, rel=1e-12)
    assert out[1, 1] == pytest.approx(major, rel=1e-12)
    assert out[0, 1] == pytest.approx(0.0, abs=1e-9 * major)


def test_an_arc_point_is_inside_the_widened_ellipse() -> None:
    """The truth 1.5 major sigmas along the ring from the estimate: outside the linear ellipse, inside the wide one."""
    r, sd_major, sd_minor = 116.0, 60.0, 0.2
    cov = np.diag([sd_minor**2, sd_major**2])  # minor axis north (radial), major east (tangent)
    arc = 1.5 * sd_major / r  # the angle along the ring
    # The estimate at (r, 0) from the centre; the truth on the ring at that angle.
    d = np.array([r * math.cos(arc) - r, r * math.sin(arc)])
    out, _ = ring_widened(cov, r)
    assert float(d @ np.linalg.solve(cov, d)) > 100.0
    assert float(d @ np.linalg.solve(out, d)) < 9.21  # chi-square(2) 99 %


@pytest.mark.parametrize("angle", [0.3, 1.2, -2.0])
def test_turning_the_problem_turns_the_answer(angle: float) -> None:
    cov = np.array([[900.0, 300.0], [300.0, 200.0]])
    out, bent = ring_widened(cov, 50.0)
    out_t, bent_t = ring_widened(turned(cov, angle), 50.0)
    assert bent == bent_t
    np.testing.assert_allclose(out_t, turned(out, angle), rtol=1e-12, atol=1e-9 * 900.0)


@pytest.mark.parametrize("r", [0.0, -5.0, math.nan])
def test_no_ring_without_a_positive_range(r: float) -> None:
    cov = np.diag([0.01, 8100.0])
    out, bent = ring_widened(cov, r)
    assert not bent
    np.testing.assert_array_equal(out, cov)


def test_the_ring_radius_is_the_newest_range_at_or_before_a_time() -> None:
    radii = RingRadii()
    assert radii.at(5.0) == 0.0  # no range: no ring
    for t, r in ((10.0, 100.0), (30.0, 120.0), (20.0, 110.0)):  # a late range is sorted in
        radii.add(t, r)
    assert [radii.at(t) for t in (0.0, 10.0, 25.0, 30.0, 99.0)] == [100.0, 100.0, 110.0, 120.0, 120.0]

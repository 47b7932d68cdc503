"""coopnav.align: the rigid 2-D fit recovers a known transform exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopnav.align import Se2, fit_se2
from coopnav.errors import TrajectoryError


def test_a_known_rotation_and_translation_is_recovered_exactly() -> None:
    rng = np.random.default_rng(7)
    source = rng.uniform(-500.0, 500.0, size=(40, 2))
    known = Se2(math.radians(37.0), 120.0, -45.0)
    fit = fit_se2(source, known.apply(source))
    assert fit.theta == pytest.approx(known.theta, abs=1e-12)
    assert (fit.t_north, fit.t_east) == pytest.approx((120.0, -45.0), abs=1e-9)
    assert np.allclose(fit.apply(source), known.apply(source), atol=1e-9)


def test_a_rotation_past_a_half_turn_and_two_points_suffice() -> None:
    source = np.array([[0.0, 0.0], [10.0, 0.0]])
    known = Se2(math.radians(-150.0), 3.0, 4.0)
    fit = fit_se2(source, known.apply(source))
    assert fit.theta == pytest.approx(known.theta, abs=1e-12)


def test_the_rotation_turns_north_toward_east() -> None:
    # A quarter turn maps a point due north onto due east, as headings turn.
    assert Se2(math.pi / 2, 0.0, 0.0).apply([[1.0, 0.0]]) == pytest.approx(np.array([[0.0, 1.0]]))


def test_noise_leaves_the_least_squares_fit_and_a_mirror_image_is_no_rotation() -> None:
    rng = np.random.default_rng(3)
    source = rng.uniform(-100.0, 100.0, size=(200, 2))
    known = Se2(0.3, -7.0, 2.0)
    fit = fit_se2(source, known.apply(source) + rng.normal(0.0, 0.5, size=source.shape))
    assert fit.theta == pytest.approx(0.3, abs=2e-3)
    # A reflection cannot come out: the best proper rotation of a mirrored set leaves a residual.
    mirrored = source * np.array([1.0, -1.0])
    residual = fit_se2(source, mirrored).apply(source) - mirrored
    assert np.sqrt(np.mean(residual**2)) > 10.0


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        (np.zeros((3, 2)), np.zeros((4, 2)), r"must both be \(n, 2\)"),
        (np.zeros((1, 2)), np.zeros((1, 2)), "at least 2"),
    ],
)
def test_bad_inputs_are_refused(a: np.ndarray, b: np.ndarray, match: str) -> None:
    with pytest.raises(TrajectoryError, match=match):
        fit_se2(a, b)

"""Tests for coopnav.estimators.placement_gate: when a window of ranges settles the LV track's placement.

Two geometries of the ftl bench's kind: the LV runs north at 1.5 m/s and the FV
follows 20 m astern on the same line (every line of sight along the track), or
the LV turns east after 150 m, so the later ranges look across the first leg.
Ranges every 30 s with a 1 m sigma; the prior is the ftl scenario's known start
(5 m) and the default compass bias.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import float_tolerance

from coopnav.errors import ConfigError
from coopnav.estimators.placement import RangeWindow
from coopnav.estimators.placement_gate import at_least, largest_sigmas, placement_covariance, settled
from coopnav.models.drift import DriftPrior

PRIOR = DriftPrior(offset_sigma_m=5.0)
SIGMA_M = 1.0
ASTERN_M = 20.0
SPEED_MPS = 1.5
PERIOD_S = 30.0
#: relinearize.FRACTION, the share of a range sigma the gate lets curvature mispredict.
FRACTION = 0.1


def window(turn_after_m: float | None, n: int) -> RangeWindow:
    """``n`` ranges of the LV running north (turning east after ``turn_after_m``), the FV astern on its track."""
    travelled = SPEED_MPS * PERIOD_S * np.arange(1, n + 1)
    if turn_after_m is None:
        lv = np.column_stack([travelled, np.zeros(n)])
    else:
        past = np.maximum(travelled - turn_after_m, 0.0)
        lv = np.column_stack([np.minimum(travelled, turn_after_m), past])
    fv = np.column_stack([travelled - ASTERN_M, np.zeros(n)])
    rng = np.hypot(*(lv - fv).T)
    return RangeWindow(fv, lv, np.zeros(2), rng, np.full(n, SIGMA_M))


def test_a_straight_run_astern_never_settles_and_leaves_the_prior_across_the_track() -> None:
    w = window(None, 30)
    assert not settled(w, PRIOR, FRACTION)
    cov = placement_covariance(w, PRIOR)
    # Every line of sight is along the track: the ranges pin the shift along it, and across it
    # the shift and the rotation are the prior's alone, exactly (their Jacobians are zero).
    rounding = float_tolerance(1.0, 3 * len(w), float(np.linalg.cond(cov)))
    assert math.sqrt(cov[0, 0]) < SIGMA_M
    assert cov[1, 1] == pytest.approx(PRIOR.offset_sigma_m**2, rel=rounding)
    assert cov[2, 2] == pytest.approx(PRIOR.heading_offset_sigma**2, rel=rounding)
    # So the newest LV position is known sideways only to the shift and its lever arm times the rotation.
    across = math.hypot(PRIOR.offset_sigma_m, float(w.lv[-1, 0]) * PRIOR.heading_offset_sigma)
    assert largest_sigmas(w, PRIOR)[-1] == pytest.approx(across, rel=rounding)


def test_ranges_across_the_first_leg_settle_it() -> None:
    assert not settled(window(150.0, 4), PRIOR, FRACTION)  # still on the first leg
    w = window(150.0, 12)
    assert settled(w, PRIOR, FRACTION)
    bound = np.sqrt(2.0 * FRACTION * w.sigma_m * w.range_m)
    assert np.all(largest_sigmas(w, PRIOR) <= bound)


def test_the_fraction_is_checked() -> None:
    with pytest.raises(ConfigError, match="fraction"):
        settled(window(None, 3), PRIOR, 0.0)


def test_at_least_covers_both_and_adds_nothing_where_the_floor_is_below() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        a, b = rng.standard_normal((2, 2, 2))
        cov, floor = a @ a.T + 1e-3 * np.eye(2), b @ b.T
        out = at_least(cov, floor)
        rounding = float_tolerance(float(np.max(np.abs(out))), 20, float(np.linalg.cond(cov)))
        assert np.linalg.eigvalsh(out - cov)[0] >= -rounding
        assert np.linalg.eigvalsh(out - floor)[0] >= -rounding
    # A floor inside the covariance leaves it as it is; one long across it raises only that axis.
    cov = np.diag([4.0, 1.0])
    np.testing.assert_allclose(at_least(cov, 0.5 * cov), cov, rtol=1e-12)
    np.testing.assert_allclose(at_least(cov, np.diag([0.0, 9.0])), np.diag([4.0, 9.0]), rtol=1e-12, atol=1e-12)

"""Tests for coopnav.estimators.graph.held: the estimate while the settled start holds the ranges back.

The window is test_hypotheses' mirror pair: the LV holds station 40 m off a straight line the
FV runs along, so its placement and the mirror image across the line fit the ranges alike.
"""

from __future__ import annotations

import numpy as np
import pytest

from coopnav.estimators.graph.held import grown_placement, held_placement
from coopnav.estimators.hypotheses import run_steps
from coopnav.estimators.parts import InitConfig
from coopnav.estimators.placement import RangeWindow
from coopnav.models.drift import DriftPrior
from coopnav.models.robust import CAUCHY_K

PRIOR = DriftPrior()
CONFIG = InitConfig()
K = CAUCHY_K
SIGMA_M = 0.5
OFF_LINE_M = 40.0


def mirror_window(n: int = 30) -> RangeWindow:
    t = np.arange(n) * 10.0
    fv = np.stack([np.full_like(t, 30.0), -150.0 + t], axis=-1)
    origin = np.array([30.0, 0.0])
    r = np.hypot(*(origin + np.array([OFF_LINE_M, 0.0]) - fv).T)
    return RangeWindow(fv, np.tile(origin, (n, 1)), origin, r, np.full(n, SIGMA_M))


def test_the_held_estimate_is_flagged_and_spans_both_branches() -> None:
    window = mirror_window()
    held = run_steps(held_placement(window, PRIOR, CONFIG, K))
    est = held.estimate(290.0, window.origin)
    assert est.status == "ambiguous"
    assert est.t == 290.0
    np.testing.assert_allclose(est.offset, held.placement.correction(window.origin))
    # The branches are 2 * 40 m apart at about even odds: the covariance spans them (a
    # 40 m sigma across the line), where the best placement's own claims centimetres.
    assert held.found.hypotheses[0].correction_covariance(window.origin)[0, 0] < 1.0
    assert float(np.linalg.eigvalsh(est.cov)[-1]) > (0.9 * OFF_LINE_M) ** 2


def test_the_held_estimate_stays_on_the_branch_it_reported() -> None:
    window = mirror_window()
    held = run_steps(held_placement(window, PRIOR, CONFIG, K))
    assert len(held.found.hypotheses) >= 2
    other = held.found.hypotheses[1]
    assert held.found.weights[1] > CONFIG.ambiguity_probability
    # Reported before: the second-cheapest, still plausible, so it is reported again.
    kept = grown_placement(held, window, PRIOR, CONFIG, K, was=other)
    np.testing.assert_allclose(kept.placement.correction(window.origin), other.correction(window.origin), atol=0.05)
    assert kept.chosen != 0
    # With none given, the branch the held placement reported: its cheapest.
    fresh = grown_placement(held, window, PRIOR, CONFIG, K)
    assert fresh.chosen == 0
    assert fresh.placement.cost == pytest.approx(min(h.cost for h in fresh.found.hypotheses))

"""What the pair graph says while its delayed start holds the ranges back: the best placement of those ranges.

The delayed start (:mod:`coopnav.estimators.placement_gate`) keeps the ranges out of
the solver until they settle the rigid placement of the LV's DR track, so that no
Gaussian linearised at an unsettled placement claims what the ranges do not tell
(a straight run astern: 2.9 m claimed for a 15.7 m error, then held for a mission).
Until then the solver has no correction; reporting none (``"prior"``: DR's error)
cost the incremental graphs their early ranges on the foreign logs (start-apart:
28 ranges 41-69 m off, where the first six ranges already placed it 2-20 m off).

So while the start holds, the estimate is the best placement of the held ranges
(:func:`~coopnav.estimators.hypotheses.initialise_steps`; between searches, spread over
updates as a re-check is, the last one's placements refined on each new range:
:func:`~coopnav.estimators.hypotheses.refined`), ``"ambiguous"`` because
the ranges have not settled it, with a covariance that says so: the spread of the
plausible placements (each one's own covariance and its distance from the best)
plus the placement covariance the gate judges, linearised at the prior's mean
(:func:`~coopnav.estimators.placement_gate.placement_covariance`: where a straight
run astern leaves the rotation to the prior, rather than at the best placement,
where the range ring's tilt reads as information), both scaled by the window's
variance factor. The solver's own start is unchanged: it still waits for the gate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav.estimators.hypotheses import Steps, initialise_steps, refined
from coopnav.estimators.parts import InitConfig
from coopnav.estimators.placement import SAME_MINIMUM, Hypothesis, Initialisation, RangeWindow
from coopnav.estimators.placement_gate import placement_covariance, position_covariances
from coopnav.frames import FloatArray
from coopnav.messages import RelativeEstimate
from coopnav.models.drift import DriftPrior


@dataclass(frozen=True, slots=True)
class HeldPlacement:
    """The search of the held ranges and the gate's covariance of their placement.

    Attributes:
        found: The search's placements.
        gate: The ``(u_n, u_e, phi)`` covariance at the prior's mean, scaled by the variance factor.
        probability: ``init.ambiguity_probability``: placements above it count in the spread.
    """

    found: Initialisation
    gate: FloatArray
    probability: float
    chosen: int = 0

    @property
    def placement(self) -> Hypothesis:
        """The placement the estimate reports."""
        return self.found.hypotheses[self.chosen]

    def estimate(self, t: float, lv_dr: FloatArray) -> RelativeEstimate:
        """The correction at the LV's DR position ``lv_dr`` (``(2,)``) at time ``t``, flagged ``"ambiguous"``."""
        lv = np.asarray(lv_dr, dtype=np.float64)
        here = self.placement
        offset = here.correction(lv)
        cov = self._spread(lv) + position_covariances(self.gate, (lv - here.origin)[None])[0]
        cov = (cov + cov.T) / 2.0
        flat = (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 0]), float(cov[1, 1]))
        return RelativeEstimate(t, float(offset[0]), float(offset[1]), flat, status="ambiguous")

    def _spread(self, lv: FloatArray) -> FloatArray:
        """The second moment about the reported placement's correction of every plausible one (their own included)."""
        here = self.placement.correction(lv)
        kept = [(h, w) for i, (h, w) in enumerate(zip(self.found.hypotheses, self.found.weights, strict=True))
                if w > self.probability or i == self.chosen]  # fmt: skip
        total = sum(w for _, w in kept)
        out = np.zeros((2, 2))
        for h, w in kept:
            d = h.correction(lv) - here
            out += (w / total) * (h.correction_covariance(lv) + np.outer(d, d))
        return out


def held_placement(window: RangeWindow, prior: DriftPrior, config: InitConfig, k: float) -> Steps[HeldPlacement]:
    """Search the held ranges (stepped, as a re-check is) for the estimate while the start holds.

    Args:
        window: The held ranges (three or more).
        prior: The placement's prior.
        config: The search's settings.
        k: The Cauchy width in sigmas.

    Returns:
        The held placement.
    """
    found = yield from initialise_steps(window, prior, config, k)
    return _held(window, prior, found, config)


def grown_placement(
    held: HeldPlacement, window: RangeWindow, prior: DriftPrior, config: InitConfig, k: float,
    was: Hypothesis | None = None,
) -> HeldPlacement:  # fmt: skip
    """``held`` carried to a window grown by newer ranges: its placements refined there, no grid searched.

    Args:
        held: The earlier held placement (of the same origin).
        window: The held ranges now.
        prior: The placement's prior.
        config: The search's settings.
        k: The Cauchy width in sigmas.
        was: The placement reported last (default: ``held``'s).

    Returns:
        The held placement of ``window``.
    """
    return _held(window, prior, refined(window, prior, held.found, k), config, was or held.placement)


def _held(
    window: RangeWindow, prior: DriftPrior, found: Initialisation, config: InitConfig, was: Hypothesis | None = None
) -> HeldPlacement:
    """The held placement of a search; it stays on the branch it reported (``was``) while that stays plausible.

    As a re-check moves the graph only off a branch its window rejects: two branches of
    similar cost swap places as ranges come in (noise-x10's mirror, 211 m off, came first
    at one range of the hold), and reporting whichever was cheapest jumped between them.
    """
    gate = placement_covariance(window, prior) * found.variance_factor
    chosen = 0
    if was is not None:
        # The minimum nearest the one reported, in its own Mahalanobis distance (Initialisation.unmoved's rule).
        old = np.array([was.shift[0], was.shift[1], was.rotation])
        dist = []
        for h in found.hypotheses:
            x = np.array([h.shift[0] - old[0], h.shift[1] - old[1], math.remainder(h.rotation - old[2], math.tau)])
            dist.append(float(x @ np.linalg.solve(h.covariance, x)))
        near = int(np.argmin(dist))
        if dist[near] < SAME_MINIMUM and found.weights[near] > config.ambiguity_probability:
            chosen = near
    return HeldPlacement(found, gate, config.ambiguity_probability, chosen)

"""The range noise the ranges show: the EKF's online calibration of its range variance.

A stated range sigma can be a factor of ten too small (a modem's nominal figure,
a datasheet's). The chi-square gate then rejects most ranges, the filter locks
out and re-inflates over and over, and what it does use it weights a hundred
times too high. The graphs calibrate their range sigma on the whole log; the
filter does it at each of its global checks (:mod:`.window`), from the same
window the check judges.

The window's variance factor is Helmert's variance of unit weight of its range
residuals normalised by the *stated* sigmas, corrected for the three unknowns of
a rigid placement: at a fitted placement it is the factor ``k`` on the stated
variances the ranges call for. It is made robust (:func:`window_factor`): started
from the median's (:func:`~coopnav.estimators.placement.mad_factor`, which up to
half the window being spurious cannot carry away), then its median retaken over the
ranges the filter's gate would let through at it. The residuals are taken where the check leaves the
filter: at the search's best placement when it ran (before any restart, so the
restart already fits with the new sigma), else at the filter's own state, which
fits the window.

``k`` changes only when the window's factor lies outside the range an honest
window's would keep to with probability ``1 - 2 p`` around the current ``k``
(:func:`~coopnav.estimators.placement.variance_factor_bound` at ``1 - p`` each
way, ``p`` the consistency check's false-alarm rate), so an honest filter keeps
its stated sigma and an adopted ``k`` is not chased by the median's sampling
noise. It never goes below 1: a stated sigma too large leaves the filter
conservative, never overconfident.
"""

from __future__ import annotations

import numpy as np
from scipy.special import chdtr, ndtri

from coopnav.estimators.ekf.consistency import INCONSISTENT_P
from coopnav.estimators.ekf.window import PLACEMENT_DOF
from coopnav.estimators.placement import RangeWindow, mad_factor, variance_factor_bound
from coopnav.frames import FloatArray

#: The trimmed estimate's steps, and the relative change it has settled at (far inside the
#: factor's own sampling spread, ``sqrt(2 / n)`` for ``n`` ranges).
_TRIM_STEPS = 20
_TRIM_SETTLED = 1e-3


def window_factor(window: RangeWindow, stated_sigma_m: FloatArray, gate: float) -> float:
    """The robust variance factor of the window's ranges at its LV positions, on the stated sigmas.

    The median's factor over the whole window moves with its spurious share (a fifth of the
    ranges spurious moves the median absolute residual to the 0.625 quantile of the good
    ones: a factor 1.7 too large), so the median is taken over the ranges the gate would let
    through at the factor so far, against a gated normal's median ``|x|``, until it settles. A
    median, not a mean square: residuals at a rigid placement of a drifting track have heavier
    tails than the range noise alone, which a mean square would count as noise.

    Args:
        window: The ranges with the LV positions to judge (corrected by a state or a placement).
        stated_sigma_m: Each range's stated sigma ``(n,)``.
        gate: The filter's gate on a normalised squared residual.

    Returns:
        The factor ``k`` on the stated variances (not clipped; 0 for a window that fits exactly).
    """
    rho = np.hypot(*(window.lv - window.fv).T)
    z = np.abs((window.range_m - rho) / stated_sigma_m)
    n = len(window)
    # |x| of a standard normal given x^2 <= gate has median ndtri(1/2 + P(x^2 <= gate) / 4).
    gated_median = float(ndtri(0.5 + 0.25 * chdtr(1, gate)))
    k = mad_factor(float(np.median(z)), n)
    for _ in range(_TRIM_STEPS):
        inside = z[np.square(z) <= gate * k]
        if k <= 0.0 or inside.size <= PLACEMENT_DOF:
            return k
        new = (float(np.median(inside)) / gated_median) ** 2 * n / (n - PLACEMENT_DOF)
        if abs(new - k) <= _TRIM_SETTLED * k:
            return new
        k = new
    return k


class RangeNoise:
    """The factor ``k`` on the stated range variances, decided at each global check.

    Attributes:
        factor: The current ``k`` (1: the stated sigma).
        changes: How many times ``k`` changed.
    """

    def __init__(self) -> None:
        """Start at the stated sigma."""
        self.factor = 1.0
        self.changes = 0

    def decide(self, found: float, ranges: int) -> bool:
        """Take the window's factor if the current ``k`` cannot explain it.

        Args:
            found: The window's factor on the stated variances (:func:`window_factor`).
            ranges: The window's size.

        Returns:
            Whether ``k`` changed.
        """
        bound = variance_factor_bound(ranges, 1.0 - INCONSISTENT_P)
        if not np.isfinite(found) or self.factor / bound <= found <= self.factor * bound:
            return False
        new = max(1.0, found)
        if new == self.factor:
            return False
        self.factor = new
        self.changes += 1
        return True

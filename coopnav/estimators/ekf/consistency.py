"""How far to trust the EKF's estimate: the innovations' consistency and the range ring.

**Consistency.** A range's normalised innovation squared (NIS) exceeds 1 with probability
0.317 when the filter is honest; when more of the newest ranges exceed it
than a binomial 99 % bound allows, the filter is ``"inconsistent"`` and its
covariance is scaled by the window's median NIS over chi-square(1)'s median
(the range noise the innovations show).

**The ring.** A covariance too long for the range circle it lies on (a
straight parallel run) is widened across it and flagged ``"ambiguous"``
(:func:`~coopnav.estimators.ring.ring_widened`); :class:`~coopnav.estimators.ring.RingRadii` keeps the
horizontal range of each processed range, the radius at a time.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.special import bdtrc

#: Ranges whose NIS the consistency check looks at, and the fewest it decides on.
NIS_WINDOW = 20
_NIS_MIN = 10
#: P(chi2(1) > 1) = erfc(1 / sqrt(2)), and chi-square(1)'s median.
_P_NIS_ABOVE_1 = math.erfc(1.0 / math.sqrt(2.0))
_CHI2_1_MEDIAN = 0.454936423119572
#: The consistency check's false-alarm probability.
INCONSISTENT_P = 0.01


class NisMonitor:
    """The newest :data:`NIS_WINDOW` normalised innovations squared and the verdict on them."""

    def __init__(self) -> None:
        """Start with no innovations."""
        self._nis: deque[float] = deque(maxlen=NIS_WINDOW)

    def add(self, nis: float) -> None:
        """Note one range's NIS (a NaN counts as infinite)."""
        self._nis.append(nis if math.isfinite(nis) else math.inf)

    def clear(self) -> None:
        """Forget every innovation (the filter restarted)."""
        self._nis.clear()

    def inconsistent_scale(self) -> float | None:
        """The covariance scale the innovations show if they are inconsistent, else ``None``."""
        nis = np.array(self._nis)
        if nis.size < _NIS_MIN:
            return None
        above = int(np.sum(nis > 1.0))
        if above > 0 and float(bdtrc(above - 1, nis.size, _P_NIS_ABOVE_1)) < INCONSISTENT_P:
            return max(1.0, float(np.median(nis)) / _CHI2_1_MEDIAN)
        return None

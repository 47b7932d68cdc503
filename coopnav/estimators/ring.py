"""The range ring: when one range's circle, not an ellipse, is what the data allow.

Ranges between two vehicles whose relative position barely changes (a
straight parallel run, a vehicle waiting) fix that position only on a circle
about the other vehicle. Linearised at one point of it, the covariance is a
long thin ellipse along the tangent, and the truth, somewhere else on the
arc, lies far outside its thin axis: an arc ``s`` along the tangent leaves it
by the sagitta ``s^2 / (2 r)``. :func:`ring_widened` notices when the sagitta
one major sigma out exceeds the minor sigma (the linear ellipse no longer
describes the valley) and widens the minor axis by the sagitta of a
``sqrt(2)``-sigma arc, so the ellipse covers the arc's bend where most of its
probability lies, and the estimate is then flagged ``"ambiguous"``.
"""

from __future__ import annotations

import bisect

import numpy as np

from coopnav.frames import FloatArray


def ring_widened(cov: FloatArray, horizontal_range_m: float) -> tuple[FloatArray, bool]:
    """The covariance widened for the ring's bend, and whether it had to be.

    Args:
        cov: The correction's 2x2 covariance (m^2).
        horizontal_range_m: The horizontal range the position hangs on (m).

    Returns:
        ``(covariance, widened)``.
    """
    c = np.asarray(cov, dtype=np.float64)
    if not horizontal_range_m > 0.0:
        return c, False
    w, v = np.linalg.eigh((c + c.T) / 2.0)
    major, minor = max(float(w[1]), 0.0), max(float(w[0]), 0.0)
    sagitta = major / (2.0 * horizontal_range_m)  # one major sigma out
    if sagitta * sagitta <= minor:
        return c, False
    # The bend of a sqrt(2)-sigma arc: (2 major) / (2 r), added as a variance across the ring.
    bend = major / horizontal_range_m
    return c + bend * bend * np.outer(v[:, 0], v[:, 0]), True


class RingRadii:
    """The horizontal range of every processed range, by time."""

    def __init__(self) -> None:
        """Start with none."""
        self._t: list[float] = []
        self._r: list[float] = []

    def add(self, t: float, horizontal_m: float) -> None:
        """Note a range (kept in time order: a late one is sorted in)."""
        i = bisect.bisect_right(self._t, t)
        self._t.insert(i, t)
        self._r.insert(i, horizontal_m)

    def at(self, t: float) -> float:
        """The newest range's at or before ``t`` (the first one's before any; 0 with none: no ring)."""
        if not self._r:
            return 0.0
        return self._r[max(bisect.bisect_right(self._t, t) - 1, 0)]

"""The EKF's horizon: the newest accepted ranges, relinearised together at every update.

Why. The state's covariance is long along the range ring (tens of metres) and
short across it (the range sigma). A range's information enters along its
Jacobian, and a Jacobian taken at a state tens of metres along the ring points
a few degrees off the true radial direction: an ordinary (or one-range
iterated) EKF stores that tilted information for ever, and the small axis of its
covariance then crosses the truth's error. Measured on the robustness cases'
turning paths with an exact drift model (no heading walk, so no process-noise
excuse): final NEES 19.6 against a chi-square(2) mean of 2.

What. Each accepted range joins a window of at most ``horizon_ranges``; the
state is the MAP of the window's ranges and an *anchor* prior, found by
:func:`~coopnav.estimators.ekf.window.fit_window` from the predicted state, so
every range in the window is linearised at the newest estimate. The range that
leaves the window is folded into the anchor by one linear update at the newest
estimate (the best point it will ever have), after the process noise up to its
time. The window's ranges are treated as seeing one ``theta``; the walk from the
anchor to the newest range is added to the anchor's covariance, which is cautious.

Measured (``benchmarks.robustness_subset``'s six turning and six raster cases, final
error median / mean final NEES, chi-square interval [0.73, 3.89]): one-range update
5.74 m / 21.3 and 16.1 m / 66.7; the horizon of 40 with the log's heading walk
(``drift_walk_per_sqrt_s = 3.5e-5``) 3.20 m / 2.22 and 14.8 m / 21.3. With the
default walk (1e-6) the horizon is no better (turning 6.16 m / 40.3), and on
sim-correction's seeds 0-4 it raised the RMSE (1.55, 5.19, 1.88, 1.44, 0.64 m ->
4.00, 4.20, 1.49, 6.04, 10.46 m), and on a straight parallel run its folds, linearised
at points spread along the ring, claim information along it (NEES 46): so it is
off by default.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from coopnav.estimators.ekf.window import Seen, Stacked, fit_window
from coopnav.frames import FloatArray

#: The process noise between two times.
NoiseOf = Callable[[float, float], FloatArray]
#: The unit direction at a state that no range sees (the drift model's gauge), or None.
GaugeOf = Callable[[FloatArray], "FloatArray | None"]


class Horizon:
    """An anchor prior on the state and the accepted ranges after it (at most ``size``)."""

    def __init__(self, size: int) -> None:
        """An empty horizon (:meth:`reset` gives it its anchor)."""
        self._items: deque[Seen] = deque()
        self._size = size
        self._x = np.zeros(0)
        self._p = np.zeros((0, 0))
        self._t = 0.0
        self.folded = 0

    def __len__(self) -> int:
        """The ranges in the window."""
        return len(self._items)

    def reset(self, x: FloatArray, p: FloatArray, t: float, items: list[Seen]) -> None:
        """Anchor at ``(x, p)`` valid at ``t``, with the newest ``size`` of ``items`` in the window.

        Older ones than the window holds are not expected (a restart passes its window).
        """
        self._x, self._p, self._t = np.array(x, dtype=np.float64), np.array(p, dtype=np.float64), t
        self._items = deque(items[-self._size :])

    def update(
        self, seen: Seen, x_pred: FloatArray, noise: NoiseOf, gauge_of: GaugeOf
    ) -> tuple[FloatArray, FloatArray]:
        """Add an accepted range and refit the window from the predicted state.

        Args:
            seen: The range.
            x_pred: The state predicted to its time (the fit's start, and the fold's linearisation point).
            noise: The process noise between two times.
            gauge_of: The direction at a state the fold may not move the anchor along (the estimate's own).

        Returns:
            The state and its covariance.
        """
        self._items.append(seen)
        while len(self._items) > self._size:
            self._fold(self._items.popleft(), x_pred, noise, gauge_of(x_pred))
        t_new = max(s.obs.t for s in self._items)
        prior = self._p + noise(self._t, t_new)
        x, cov, _ = fit_window(np.array(x_pred, dtype=np.float64), list(self._items), prior, self._x)
        return x, 0.5 * (cov + cov.T)

    def _fold(self, old: Seen, x_lin: FloatArray, noise: NoiseOf, gauge: FloatArray | None) -> None:
        """One linear update of the anchor with a range leaving the window, linearised at ``x_lin``."""
        if old.obs.t > self._t:
            self._p = self._p + noise(self._t, old.obs.t)
            self._t = old.obs.t
        one = Stacked.of([old])
        pred, jac = one.predict(x_lin)
        # Projected off the gauge at x_lin itself: the one-range update's direction, fixed at the last
        # restart, is stale here, and projecting off it stored information the ranges never gave
        # (final NEES 409 on a robustness turning case).
        h = jac.reshape(1, -1)
        if gauge is not None:
            h = h - np.outer(h @ gauge, gauge)
        # The range's residual about the anchor, through the linearisation at x_lin.
        y = old.obs.range_m - float(pred[0]) - float((h @ (self._x - x_lin))[0])
        r = old.sigma**2
        k = (self._p @ h.T) / (float((h @ self._p @ h.T)[0, 0]) + r)
        a = np.eye(self._x.size) - k @ h
        self._x = self._x + k[:, 0] * y
        self._p = a @ self._p @ a.T + r * (k @ k.T)
        self._p = 0.5 * (self._p + self._p.T)
        self.folded += 1

"""Distances two vehicles have travelled, for Eq. 27's allowance: since a mark, or since a time.

The FV's on its own DR, the LV's on its reports (:class:`~coopnav.onboard.OnboardController`).
"""

from __future__ import annotations

import bisect
import math


class Odometer:
    """Distances each vehicle has moved (the FV on its DR, the LV on its reports), a mark, and their history."""

    def __init__(self) -> None:
        self._total = {"lv": 0.0, "fv": 0.0}
        self._marked = {"lv": 0.0, "fv": 0.0}
        self._last: dict[str, tuple[float, float]] = {}
        # Each vehicle's (time, total) after every move, for distances since a time.
        self._times: dict[str, list[float]] = {"lv": [], "fv": []}
        self._totals: dict[str, list[float]] = {"lv": [], "fv": []}

    def move(self, who: str, t: float, north: float, east: float) -> None:
        """Add a vehicle's move to a new position (``who``: ``"lv"`` or ``"fv"``; ``t`` its time, s)."""
        last = self._last.get(who)
        if last is not None:
            self._total[who] += math.hypot(north - last[0], east - last[1])
        self._last[who] = (north, east)
        times = self._times[who]
        if times and t < times[-1]:
            return  # a report overtaken by a newer one: its distance is counted, its time is not the newest
        times.append(t)
        self._totals[who].append(self._total[who])

    def since(self, t: float) -> tuple[float, float]:
        """``(lv_m, fv_m)`` travelled since time ``t`` (from the start if ``t`` precedes every move)."""
        out = []
        for who in ("lv", "fv"):
            at = bisect.bisect_right(self._times[who], t) - 1
            out.append(self._total[who] - (self._totals[who][at] if at >= 0 else 0.0))
        return (out[0], out[1])

    def mark(self) -> None:
        """Set the mark at the distances travelled so far."""
        self._marked = dict(self._total)

    def since_mark(self) -> tuple[float, float]:
        """``(lv_m, fv_m)`` since the last mark."""
        return (self._total["lv"] - self._marked["lv"], self._total["fv"] - self._marked["fv"])

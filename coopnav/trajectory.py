"""One vehicle's estimated track: times and poses, as every result and score uses it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopnav.frames import FloatArray


def _frozen(a: FloatArray) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, slots=True)
class Trajectory:
    """One vehicle's smoothed track.

    Attributes:
        vehicle: The vehicle.
        t: Times (s), increasing.
        north: North (m).
        east: East (m).
        heading: Heading (rad, wrapped to ``[-pi, pi)``).
    """

    vehicle: str
    t: FloatArray
    north: FloatArray
    east: FloatArray
    heading: FloatArray

    def __post_init__(self) -> None:
        sizes = {a.shape for a in (self.t, self.north, self.east, self.heading)}
        if len(sizes) != 1 or len(next(iter(sizes))) != 1:
            raise ValueError(f"{self.vehicle}: t, north, east, heading must be 1-D of one length; got {sizes}")
        for name in ("t", "north", "east", "heading"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    @property
    def positions(self) -> FloatArray:
        """``(n, 2)`` north, east."""
        return np.column_stack([self.north, self.east])

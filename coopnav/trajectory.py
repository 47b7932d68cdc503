"""One vehicle's track as a result: frozen arrays of time, position, heading and, optionally, covariance.

What an estimator, a pipeline or a dataset hands back, and what scoring
(:mod:`coopnav.eval`) compares. The streaming input an estimator reads is
:class:`~coopnav.estimators.track.DrTrack`; this is the finished track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopnav.errors import TrajectoryError
from coopnav.frames import ArrayLike, BoolArray, FloatArray, wrap_angle

#: A position covariance is 2x2 (north, east).
_COV_SHAPE = (2, 2)
#: Row layouts :meth:`Trajectory.from_rows` reads: ``(t, north, east)`` and ``(t, north, east, heading)``.
_ROW_WIDTHS = (3, 4)


def _frozen(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, slots=True)
class Trajectory:
    """One vehicle's track.

    Attributes:
        vehicle: The vehicle.
        t: Times (s), strictly increasing.
        north: North (m).
        east: East (m).
        heading: Heading (rad, wrapped to ``[-pi, pi)``).
        covariance: ``(n, 2, 2)`` north-east position covariance (m^2) at each time, or ``None``.
    """

    vehicle: str
    t: FloatArray
    north: FloatArray
    east: FloatArray
    heading: FloatArray
    covariance: FloatArray | None = None

    def __post_init__(self) -> None:
        arrays = {name: _frozen(getattr(self, name)) for name in ("t", "north", "east", "heading")}
        shapes = {a.shape for a in arrays.values()}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1:
            raise TrajectoryError(f"{self.vehicle}: t, north, east, heading must be 1-D of one length; got {shapes}")
        if np.any(np.diff(arrays["t"]) <= 0.0):
            raise TrajectoryError(f"{self.vehicle}: times must increase strictly; sort them and drop repeats")
        arrays["heading"] = _frozen(wrap_angle(arrays["heading"]))
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
        if self.covariance is not None:
            cov = _frozen(self.covariance)
            if cov.shape != (arrays["t"].size, *_COV_SHAPE):
                raise TrajectoryError(
                    f"{self.vehicle}: covariance has shape {cov.shape}; give ({arrays['t'].size}, 2, 2) or None"
                )
            object.__setattr__(self, "covariance", cov)

    @classmethod
    def from_rows(cls, vehicle: str, rows: ArrayLike) -> Trajectory:
        """A track from ``(t, north, east)`` or ``(t, north, east, heading)`` rows (heading 0 when absent).

        Args:
            vehicle: The vehicle.
            rows: ``(n, 3)`` or ``(n, 4)`` rows in time order.

        Returns:
            The track.

        Raises:
            TrajectoryError: If the rows have another shape.
        """
        a = np.asarray(rows, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] not in _ROW_WIDTHS:
            raise TrajectoryError(f"{vehicle}: rows have shape {a.shape}; give (n, 3) or (n, 4) rows")
        heading = a[:, 3] if a.shape[1] == _ROW_WIDTHS[1] else np.zeros(a.shape[0])
        return cls(vehicle, a[:, 0], a[:, 1], a[:, 2], heading)

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def positions(self) -> FloatArray:
        """``(n, 2)`` north, east."""
        return np.column_stack([self.north, self.east])

    def covers(self, times: ArrayLike) -> BoolArray:
        """Which of ``times`` lie within the track's time span (both ends included).

        Args:
            times: Times (s).

        Returns:
            A boolean per time; all ``False`` for an empty track.
        """
        t = np.asarray(times, dtype=np.float64)
        if not self.t.size:
            return np.zeros(t.shape, dtype=np.bool_)
        return np.asarray((t >= self.t[0]) & (t <= self.t[-1]))

    def at(self, times: ArrayLike) -> Trajectory:
        """The track at ``times``, interpolated linearly between its samples (heading the short way round).

        The arithmetic is :meth:`coopnav.estimators.track.DrTrack.at`'s (``p0 + w (p1 - p0)``),
        so a DR track interpolated either way gives the same numbers to the bit. The
        covariance, if any, is not carried (it does not interpolate linearly).

        Args:
            times: Times (s), increasing, within the track's span.

        Returns:
            The track at those times.

        Raises:
            TrajectoryError: If a time lies outside the span (there is nothing to interpolate there).
        """
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if not t.size:
            return Trajectory(self.vehicle, t, t, t, t)
        outside = ~self.covers(t)
        if outside.any():
            span = f"[{self.t[0]:g}, {self.t[-1]:g}] s" if self.t.size else "empty"
            raise TrajectoryError(
                f"{self.vehicle}: t={t[outside][0]:g} s is outside the track's span {span}; "
                "ask only where covers() is true"
            )
        # The sample at or before each time and the next; on the last sample both are it (w = 0),
        # so a time on a sample returns that sample exactly, as DrTrack does.
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 1)
        j = np.minimum(i + 1, self.t.size - 1)
        gap = self.t[j] - self.t[i]
        w = np.where(j > i, (t - self.t[i]) / np.where(j > i, gap, 1.0), 0.0)

        def lerp(a: FloatArray) -> FloatArray:
            return np.asarray(a[i] + w * (a[j] - a[i]))

        turn = wrap_angle(self.heading[j] - self.heading[i])
        return Trajectory(self.vehicle, t, lerp(self.north), lerp(self.east), self.heading[i] + w * turn)

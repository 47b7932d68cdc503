"""The one fixed set of statistics of an error series, and the error lengths it is taken of."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from coopnav.errors import TrajectoryError
from coopnav.frames import ArrayLike, FloatArray

#: Coordinates per point: (north, east).
_DIMS = 2


@dataclass(frozen=True, slots=True)
class ErrorStats:
    """The statistics of one series of error lengths (m), in time order.

    Attributes:
        rmse: Root mean square.
        mean: Mean.
        median: Median.
        std: Standard deviation (population, ``ddof=0``, as evo's).
        min: Smallest.
        max: Largest.
        final: The last one (where a run ended up).
        n: How many.
    """

    #: The statistics' names, in the order :meth:`as_dict` gives them.
    NAMES: ClassVar[tuple[str, ...]] = ("rmse", "mean", "median", "std", "min", "max", "final")

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    final: float
    n: int

    @classmethod
    def of(cls, errors: ArrayLike) -> ErrorStats:
        """The statistics of a non-empty series.

        Args:
            errors: Error lengths (m), 1-D, in time order.

        Returns:
            The statistics.

        Raises:
            TrajectoryError: If the series is empty or not 1-D.
        """
        e = np.asarray(errors, dtype=np.float64)
        if e.ndim != 1 or not e.size:
            raise TrajectoryError(f"errors have shape {e.shape}; give a non-empty 1-D series (error_stats allows none)")
        return cls(float(np.sqrt(np.mean(e**2))), float(np.mean(e)), float(np.median(e)), float(np.std(e)),
                   float(e.min()), float(e.max()), float(e[-1]), int(e.size))  # fmt: skip

    def as_dict(self, prefix: str = "", names: Iterable[str] = NAMES) -> dict[str, float]:
        """The statistics as result-file fields: ``{prefix}{name}_m``.

        Args:
            prefix: Put before each name (e.g. ``"track_"``).
            names: Which statistics (default all, in :attr:`NAMES` order).

        Returns:
            Field -> value (m).
        """
        return {f"{prefix}{name}_m": float(getattr(self, name)) for name in names}


def error_stats(errors: ArrayLike) -> ErrorStats | None:
    """The statistics of a series, or ``None`` for an empty one (no statistic of nothing).

    Args:
        errors: Error lengths (m), 1-D, in time order.

    Returns:
        The statistics, or ``None``.
    """
    return ErrorStats.of(errors) if np.size(errors) else None


def distances(estimate: ArrayLike, truth: ArrayLike) -> FloatArray:
    """Lengths of the errors between ``(n, 2)`` estimated and true points (north, east).

    Args:
        estimate: Estimated points.
        truth: True points.

    Returns:
        ``(n,)`` error lengths (m).

    Raises:
        TrajectoryError: If the shapes differ.
    """
    a, b = np.asarray(estimate, dtype=np.float64), np.asarray(truth, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != _DIMS:
        raise TrajectoryError(f"estimate {a.shape} and truth {b.shape} must both be (n, 2); pair each point")
    d = a - b
    return np.asarray(np.hypot(d[:, 0], d[:, 1]))

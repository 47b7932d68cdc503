"""The result record of a closed-form relative-navigation correction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from coopnav.correction.testpoints import ObservabilityReport
from coopnav.errors import GeometryError
from coopnav.frames import FloatArray
from coopnav.messages import RelativeEstimate

Method = Literal["two-point", "multi-point"]


@dataclass(frozen=True, slots=True)
class Correction:
    """A correction factor: add it to the LV's reported position (Eq. 24).

    Attributes:
        north: Correction, north component (m).
        east: Correction, east component (m).
        method: ``"two-point"`` or ``"multi-point"``.
        consistent: Whether the ranges admit an exact fit: the two circles
            intersect (two-point) or the solve converged (multi-point).
        range_gap_m: Two-point only: how far the range circles miss each other
            when they do not intersect (0 when they do).
        residual_rms_m: RMS of the range residuals at the solution.
        covariance: Row-major 2x2 covariance (m^2) for the given range sigma.
        alternative: Two-point only: the other circle intersection, on the far
            side of the baseline (``None`` for multi-point or no intersection).
        iterations: Solver iterations (0 for the closed-form two-point).
        observability: Two-point only: where the LV sits against the TP
            baseline (the Matos optimal area).
    """

    north: float
    east: float
    method: Method
    consistent: bool
    range_gap_m: float
    residual_rms_m: float
    covariance: tuple[float, float, float, float]
    alternative: tuple[float, float] | None = None
    iterations: int = 0
    observability: ObservabilityReport | None = None

    @property
    def vector(self) -> FloatArray:
        """The correction as a ``(north, east)`` array."""
        return np.array([self.north, self.east])

    @property
    def cov(self) -> FloatArray:
        """The covariance as a 2x2 array (m^2)."""
        return np.array(self.covariance, dtype=np.float64).reshape(2, 2)

    def as_estimate(self, t: float) -> RelativeEstimate:
        """The correction as a :class:`~coopnav.messages.RelativeEstimate` at time ``t``.

        Args:
            t: Time the estimate applies to (s).

        Returns:
            The relative estimate.

        Raises:
            GeometryError: If the covariance is unbounded (tangent range circles).
        """
        if not all(map(math.isfinite, self.covariance)):
            raise GeometryError(
                f"the {self.method} correction ({self.north:.3f}, {self.east:.3f}) has an unbounded covariance "
                "(tangent range circles); take another range before using it"
            )
        return RelativeEstimate(t, self.north, self.east, self.covariance)


def cov_tuple(cov: FloatArray) -> tuple[float, float, float, float]:
    """Flatten a 2x2 covariance into the row-major tuple the records hold.

    Args:
        cov: A 2x2 array.

    Returns:
        ``(c00, c01, c10, c11)``.
    """
    c = np.asarray(cov, dtype=np.float64)
    return (float(c[0, 0]), float(c[0, 1]), float(c[1, 0]), float(c[1, 1]))

"""What a relative-navigation estimator says: the correction, its covariance and its status."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from coopnav import fieldchecks as check
from coopnav.errors import MessageError
from coopnav.frames import FloatArray

EstimateStatus = Literal["ok", "prior", "ambiguous", "inconsistent"]

ESTIMATE_STATUSES: tuple[EstimateStatus, ...] = ("ok", "prior", "ambiguous", "inconsistent")

_COVARIANCE_SIZE = 4  # row-major 2x2


@dataclass(frozen=True, slots=True)
class RelativeEstimate:
    """An estimate of the relative-navigation correction.

    The offset is what the FV adds to the LV's reported position so that the
    corrected LV position, relative to the FV's own DR, matches the true
    relative position (the thesis's Eq. 24).

    Attributes:
        t: Time the estimate applies to (s).
        offset_north: Correction, north component (m).
        offset_east: Correction, east component (m).
        covariance: Row-major 2x2 covariance of the offset (m^2).
        status: How far to trust it (:data:`ESTIMATE_STATUSES`): ``"ok"``; ``"prior"`` (no
            range has constrained it yet: the covariance is the prior's); ``"ambiguous"``
            (the ranges fit another, distinct correction about as well, such as a straight
            run's mirror image: the covariance spans the alternatives); ``"inconsistent"``
            (the ranges do not fit the estimate within their noise).
    """

    t: float
    offset_north: float
    offset_east: float
    covariance: tuple[float, float, float, float]
    status: EstimateStatus = "ok"

    def __post_init__(self) -> None:
        check.finite(
            "RelativeEstimate", t=self.t, offset_north=self.offset_north,
            offset_east=self.offset_east,
        )  # fmt: skip
        if not isinstance(self.status, str) or self.status not in ESTIMATE_STATUSES:
            raise MessageError(f"RelativeEstimate.status={self.status!r}: choose one of {', '.join(ESTIMATE_STATUSES)}")
        flat = self.covariance
        if not isinstance(flat, tuple | list) or len(flat) != _COVARIANCE_SIZE or not all(map(check.is_real, flat)):
            raise MessageError(f"RelativeEstimate.covariance={check.shown(flat)} must be a tuple of 4 numbers")
        nn, ne, en, ee = map(float, flat)
        if not all(map(math.isfinite, (nn, ne, en, ee))):
            raise MessageError(f"RelativeEstimate.covariance={self.covariance!r} is not finite")
        scale = max(1.0, abs(nn), abs(ne), abs(en), abs(ee))
        # Symmetry and PSD are checked to the precision a float64 2x2 product keeps. The smaller
        # eigenvalue of the symmetric part in closed form (every smoothed estimate is checked:
        # numpy's eigvalsh on a 2x2 cost more than the estimate's own arithmetic).
        tol = 1e-9 * scale
        off = (ne + en) / 2.0
        smallest = (nn + ee) / 2.0 - math.hypot((nn - ee) / 2.0, off)
        if abs(ne - en) > tol or smallest < -tol:
            raise MessageError(
                f"RelativeEstimate.covariance={self.covariance!r} is not symmetric positive semi-definite"
            )

    @property
    def offset(self) -> FloatArray:
        """The offset as a ``(north, east)`` array."""
        return np.array([self.offset_north, self.offset_east])

    @property
    def cov(self) -> FloatArray:
        """The covariance as a 2x2 array."""
        return np.array(self.covariance, dtype=np.float64).reshape(2, 2)

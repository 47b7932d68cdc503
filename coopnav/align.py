"""Rigid 2-D alignment (rotation and translation, no scale) of an estimate onto a reference.

Ranges between vehicles see only the fleet's shape: a common rotation and
translation of every track (the gauge) is fixed by the origin priors alone. So
besides the raw error, an estimate is scored after the one SE(2) transform that
best maps it onto the truth, fitted over every vehicle at once. The fit is the
least-squares one of Kabsch and Umeyama (1991) without the scale, in its 2-D
closed form: the rotation angle comes straight from the centred
cross-covariance (no SVD, and no reflection can come out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav.errors import TrajectoryError
from coopnav.frames import ArrayLike, FloatArray

#: Fewer points cannot fix a rotation.
_MIN_POINTS = 2
#: Coordinates per point: (north, east).
_DIMS = 2


@dataclass(frozen=True, slots=True)
class Se2:
    """A rigid 2-D transform ``p -> R(theta) p + t`` in (north, east).

    Attributes:
        theta: Rotation (rad, from north toward east, as headings).
        t_north: Translation north (m).
        t_east: Translation east (m).
    """

    theta: float
    t_north: float
    t_east: float

    @property
    def rotation(self) -> FloatArray:
        """The 2x2 rotation matrix acting on ``(north, east)`` columns."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.array([[c, -s], [s, c]])

    def apply(self, points: ArrayLike) -> FloatArray:
        """Transform ``(n, 2)`` points (north, east).

        Args:
            points: The points.

        Returns:
            The transformed points, ``(n, 2)``.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.asarray(p @ self.rotation.T + np.array([self.t_north, self.t_east]))


def fit_se2(source: ArrayLike, target: ArrayLike) -> Se2:
    """The rotation and translation that best map ``source`` onto ``target`` (least squares).

    Args:
        source: ``(n, 2)`` points (e.g. every vehicle's estimate, stacked).
        target: ``(n, 2)`` corresponding points (their truth).

    Returns:
        The transform minimising ``sum |R source_i + t - target_i|^2``.

    Raises:
        TrajectoryError: If the shapes differ or there are fewer than two points.
    """
    a = np.asarray(source, dtype=np.float64)
    b = np.asarray(target, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != _DIMS:
        raise TrajectoryError(f"source and target must both be (n, 2); got {a.shape} and {b.shape}; pair each point")
    if a.shape[0] < _MIN_POINTS:
        raise TrajectoryError(f"need at least {_MIN_POINTS} points to fit a rotation; got {a.shape[0]}; give more")
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    # sum b_i' R a_i = trace(R H) = cos(theta) (h00 + h11) + sin(theta) (h01 - h10): its maximum
    # is at this angle, which is what the SVD gives in 2-D, always a proper rotation.
    theta = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    rot = Se2(theta, 0.0, 0.0).rotation
    t = cb - rot @ ca
    return Se2(theta, float(t[0]), float(t[1]))

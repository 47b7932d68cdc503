"""The fixed-beacon EKF's models: the DR prediction of its pose and the range to a beacon.

The state is ``(north, east, heading)`` (:data:`POSE_DIM`), then the optional
per-beacon range biases and common range scale error at the slots the filter
gives. Pure functions of the state; the filter's bookkeeping is
:class:`~coopnav.estimators.beacon_ekf.BeaconEkf`.
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from coopnav.estimators.ekf import HxFunction
from coopnav.frames import FloatArray
from coopnav.models.range import range_residual

POSE_DIM = 3
"""The pose's part of the state: ``(north, east, heading)``."""


def predict(x: FloatArray, p: FloatArray, inc: gtsam.Pose2, sigmas: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The state and covariance moved along a DR increment in the body frame.

    Args:
        x: The state, ``(n,)``.
        p: Its covariance, ``(n, n)``.
        inc: The DR increment (body frame).
        sigmas: The increment's noise, ``(3,)`` (body ``x``, ``y``, heading).

    Returns:
        The new ``(x, P)``; the inputs are not modified.
    """
    dim = x.shape[0]
    c, s = math.cos(x[2]), math.sin(x[2])
    dx, dy = inc.x(), inc.y()
    f = np.eye(dim)
    f[0, 2], f[1, 2] = -s * dx - c * dy, c * dx - s * dy
    g = np.zeros((dim, POSE_DIM))
    g[:2, :2] = [[c, -s], [s, c]]
    g[2, 2] = 1.0
    x = x.copy()
    x[0] += c * dx - s * dy
    x[1] += s * dx + c * dy
    x[2] += inc.theta()
    return x, f @ p @ f.T + g @ np.diag(np.square(sigmas)) @ g.T


def range_model(where: FloatArray, dim: int, slot: int | None, scale_slot: int | None) -> tuple[HxFunction, HxFunction]:
    """The predicted horizontal range to a beacon ``h(x)`` (shape ``(1,)``) and its Jacobian ``(1, n)``.

    Args:
        where: The beacon's ``(north, east)`` (m).
        dim: The state's size.
        slot: The beacon's range-bias slot in the state, or ``None``.
        scale_slot: The common range-scale slot, or ``None``.

    Returns:
        ``(hx, jacobian)``, exactly what filterpy's update is given.
    """

    def parts(x: FloatArray) -> tuple[float, FloatArray, float]:
        bias = float(x[slot]) if slot is not None else 0.0
        scale = float(x[scale_slot]) if scale_slot is not None else 0.0
        pred, d_a, _, r = range_residual(x[:2], where, 0.0, bias, scale)
        return pred, d_a, r

    def hx(x: FloatArray) -> FloatArray:
        return np.array([parts(x)[0]])

    def jacobian(x: FloatArray) -> FloatArray:
        _, d_a, r = parts(x)
        h = np.zeros((1, dim))
        h[0, :2] = d_a
        if slot is not None:
            h[0, slot] = 1.0
        if scale_slot is not None:
            h[0, scale_slot] = r
        return h

    return hx, jacobian

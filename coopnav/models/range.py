"""The acoustic range model between two points with a known depth difference.

Written once and shared: the closed-form corrections, and later the EKF and the
factor graph, predict ranges and their Jacobians with these functions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from coopnav.frames import ArrayLike, FloatArray


class RangePrediction(NamedTuple):
    """A predicted slant range and its Jacobians.

    Attributes:
        range_m: Predicted slant range, shape ``S``.
        d_a: Jacobian of the range with respect to point ``a``, shape ``S + (2,)``.
        d_b: Jacobian with respect to point ``b``, shape ``S + (2,)``.
    """

    range_m: FloatArray
    d_a: FloatArray
    d_b: FloatArray


def slant_range(a: ArrayLike, b: ArrayLike, dz: ArrayLike = 0.0) -> RangePrediction:
    """Slant range between horizontal points ``a`` and ``b`` separated by ``dz`` vertically.

    ``r = sqrt(|a - b|^2 + dz^2)``. Where ``r`` is zero the range is not
    differentiable; the Jacobian there is set to zero (a valid subgradient).

    Args:
        a: ``(north, east)`` points, shape ``S + (2,)``.
        b: ``(north, east)`` points, broadcastable against ``a``.
        dz: Depth differences (m), broadcastable against ``S``.

    Returns:
        The range and its Jacobians with respect to ``a`` and ``b``.
    """
    diff = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    dz_arr = np.asarray(dz, dtype=np.float64)
    # hypot, not sqrt of squares: tiny depth differences must not underflow to zero.
    r = np.hypot(np.hypot(diff[..., 0], diff[..., 1]), dz_arr)
    safe = np.where(r > 0.0, r, 1.0)
    d_a = np.where((r > 0.0)[..., None], diff / safe[..., None], 0.0)
    return RangePrediction(range_m=np.asarray(r), d_a=d_a, d_b=-d_a)


class HorizontalRange(NamedTuple):
    """Slant ranges projected onto the horizontal plane.

    Attributes:
        range_m: Horizontal ranges, shape ``S`` (clamped at zero).
        shortfall_m: How much shorter than ``|dz|`` each slant range was (zero
            when the slant range is long enough to reach the other depth).
    """

    range_m: FloatArray
    shortfall_m: FloatArray


def horizontal_range(slant_m: ArrayLike, dz: ArrayLike = 0.0) -> HorizontalRange:
    """Project slant ranges to horizontal ranges using the known depth difference.

    A slant range shorter than the depth difference (a spurious range) cannot
    be projected; it is clamped to a horizontal range of zero and the amount it
    fell short is reported so the caller can flag it.

    Args:
        slant_m: Measured slant ranges (m), shape ``S``.
        dz: Depth differences (m), broadcastable against ``S``.

    Returns:
        The horizontal ranges and the shortfalls.
    """
    r = np.asarray(slant_m, dtype=np.float64)
    dz_arr = np.abs(np.asarray(dz, dtype=np.float64))
    h2 = r * r - dz_arr * dz_arr
    h = np.sqrt(np.maximum(h2, 0.0))
    shortfall = np.maximum(dz_arr - r, 0.0)
    return HorizontalRange(range_m=np.asarray(h), shortfall_m=np.asarray(shortfall + 0.0 * h))


def range_residual(
    a: FloatArray, b: FloatArray, measured_m: float, bias_m: float = 0.0, scale: float = 0.0
) -> tuple[float, FloatArray, FloatArray, float]:
    """The range factor's error ``(1 + s) |a - b| + bias - z`` and its Jacobians.

    Written on :func:`slant_range` (with the depth already projected out), so the
    beacon EKF and the graph's custom factor share one model.

    Args:
        a: ``(north, east)`` of one end.
        b: ``(north, east)`` of the other.
        measured_m: Measured (horizontal) range ``z``.
        bias_m: Range bias.
        scale: Range scale error ``s``.

    Returns:
        ``(error, d_a, d_b, r)``: the error, its gradients with respect to ``a``
        and ``b`` (shape ``(2,)``), and the geometric range (the gradient with
        respect to ``s``; the one with respect to the bias is 1).
    """
    pred = slant_range(a, b)
    r = float(pred.range_m)
    return (1.0 + scale) * r + bias_m - measured_m, (1.0 + scale) * pred.d_a, (1.0 + scale) * pred.d_b, r

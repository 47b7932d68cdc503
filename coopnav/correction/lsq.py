"""Range residuals and their curvature, shared by the two-point and multi-point solves.

The unknown is the correction ``c`` (north, east). A TP's position relative to
the LV is ``d_i`` and the FV's depth below the LV there is ``dz_i``; the range
model predicts ``|d_i - c|`` in the horizontal plane (Eq. 25), through
:func:`coopnav.models.slant_range`. All functions broadcast over a leading
batch of independent corrections.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from coopnav.frames import ArrayLike, FloatArray
from coopnav.models import slant_range


class Residuals(NamedTuple):
    """Range residuals at a candidate correction.

    Attributes:
        f: Predicted minus measured range, shape ``(R, K)``.
        jac: Jacobian of ``f`` with respect to the correction, ``(R, K, 2)``.
        predicted: Predicted slant ranges, ``(R, K)``.
    """

    f: FloatArray
    jac: FloatArray
    predicted: FloatArray


def residuals(c: ArrayLike, d: ArrayLike, dz: ArrayLike, ranges: ArrayLike) -> Residuals:
    """Range residuals and Jacobians for corrections ``c``.

    Args:
        c: Corrections, shape ``(R, 2)``.
        d: TP positions relative to the LV, shape ``(R, K, 2)``.
        dz: FV depth below the LV at each TP, broadcastable to ``(R, K)``.
        ranges: Measured slant ranges, shape ``(R, K)``.

    Returns:
        The residuals.
    """
    c_arr = np.asarray(c, dtype=np.float64)
    pred = slant_range(c_arr[:, None, :], d, dz)
    f = pred.range_m - np.asarray(ranges, dtype=np.float64)
    return Residuals(f=f, jac=pred.d_a, predicted=pred.range_m)


def cost_hessian(res: Residuals) -> FloatArray:
    """The exact Hessian of half the sum of squared range residuals.

    ``H = J^T J + sum_i f_i (I - g_i g_i^T) / r_i`` with ``g_i`` the range
    gradient. The second term is what keeps the curvature across the baseline
    positive when the range circles do not intersect, where Gauss-Newton's
    ``J^T J`` alone is singular.

    Args:
        res: Residuals at the solution.

    Returns:
        Hessians, shape ``(R, 2, 2)``.
    """
    j = res.jac
    jtj = np.einsum("rki,rkj->rij", j, j)
    r = np.where(res.predicted > 0.0, res.predicted, np.inf)
    eye = np.eye(2)[None, None, :, :]
    curvature = (eye - j[..., :, None] * j[..., None, :]) / r[..., None, None]
    return np.asarray(jtj + np.einsum("rk,rkij->rij", res.f, curvature))


def laplace_covariance(res: Residuals, range_sigma_m: float) -> FloatArray:
    """Covariance of the correction from the cost curvature (Laplace approximation).

    Where the curvature is singular (tangent range circles, the one geometry
    that cannot say which way across the baseline the LV lies) the variance is
    infinite rather than invented.

    Args:
        res: Residuals at the solution.
        range_sigma_m: One-sigma range noise (m).

    Returns:
        Covariances, shape ``(R, 2, 2)``; entries are ``inf`` where unbounded.
    """
    h = cost_hessian(res)
    det = h[:, 0, 0] * h[:, 1, 1] - h[:, 0, 1] * h[:, 1, 0]
    scale = np.maximum(np.abs(h[:, 0, 0]) + np.abs(h[:, 1, 1]), np.finfo(np.float64).tiny)
    # A determinant below eps times the squared trace is a singular 2x2 to float64 precision.
    ok = det > np.finfo(np.float64).eps * scale * scale
    safe_det = np.where(ok, det, 1.0)
    inv = np.empty_like(h)
    inv[:, 0, 0] = h[:, 1, 1] / safe_det
    inv[:, 1, 1] = h[:, 0, 0] / safe_det
    inv[:, 0, 1] = -h[:, 0, 1] / safe_det
    inv[:, 1, 0] = -h[:, 1, 0] / safe_det
    inv[~ok] = np.inf
    return np.asarray(inv * range_sigma_m**2)

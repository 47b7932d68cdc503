"""Multi-point correction: least squares on the thesis's Eq. 25 over three or more TPs.

``R_i = sqrt(|d_i - c|^2 + dz_i^2)`` for TP positions ``d_i`` relative to the
LV (Eq. 14) and the correction ``c``. Differences of the squared equations are
linear in ``c``, which gives a unique starting point whenever the TPs are not
collinear (so, unlike the MATLAB's ``fsolve`` from (10, 10), no start can land
on the mirror solution); Levenberg-Marquardt then minimises the range
residuals themselves. Three non-collinear TPs remove the two-point
wrong-side-of-the-baseline ambiguity.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from coopnav import validate
from coopnav.correction.lsq import Residuals, laplace_covariance, residuals
from coopnav.correction.result import Correction, cov_tuple
from coopnav.errors import GeometryError, MessageError
from coopnav.frames import ArrayLike, BoolArray, FloatArray
from coopnav.validate import point_text

_EPS = float(np.finfo(np.float64).eps)
# Collinear to float64 precision: the TP cloud's thin axis is below sqrt(eps)
# of its long axis, where the squared-range differences lose every digit.
_COLLINEAR_REL = math.sqrt(_EPS)
#: Converged once a step moves the solution by a few ulps of the geometry's scale (public so that
#: tests bound the solution from the same number).
STEP_ULPS = 64.0
_LAMBDA0 = 1e-3
_LAMBDA_STEP = 10.0
_LAMBDA_MAX = 1.0 / _EPS


class MultiPointBatch(NamedTuple):
    """Multi-point corrections for a batch of ``R`` procedures.

    Attributes:
        correction: Solutions, shape ``(R, 2)``.
        residual_rms_m: RMS range residual at each solution, ``(R,)``.
        iterations: Levenberg-Marquardt iterations used, ``(R,)``.
        converged: Whether each solve met its tolerance, ``(R,)``.
        final: The residuals at the solutions.
    """

    correction: FloatArray
    residual_rms_m: FloatArray
    iterations: npt.NDArray[np.int64]
    converged: BoolArray
    final: Residuals


def check_not_collinear(d: ArrayLike) -> None:
    """Raise if the TPs of any procedure are collinear (or coincide).

    Args:
        d: TP positions relative to the LV, shape ``(K, 2)`` or ``(R, K, 2)``.

    Raises:
        GeometryError: Naming the TPs and their perpendicular spread.
    """
    pts = np.asarray(d, dtype=np.float64)
    pts = pts[None] if pts.ndim == 2 else pts
    centred = pts - pts.mean(axis=1, keepdims=True)
    sv = np.linalg.svd(centred, compute_uv=False)
    bad = sv[:, 1] <= _COLLINEAR_REL * np.maximum(sv[:, 0], 1.0)
    if np.any(bad):
        i = int(np.argmax(bad))
        names = ", ".join(f"TP{k + 1} ({p[0]:.3f}, {p[1]:.3f})" for k, p in enumerate(pts[i]))
        raise GeometryError(
            f"{names} are collinear (spread across their line {sv[i, 1]:.3g} m): the mirror "
            "solutions cannot be told apart; move a test point off the line"
        )


def linear_start(d: FloatArray, dz: FloatArray, ranges: FloatArray) -> FloatArray:
    """Solve the squared-range differences, which are linear in the correction.

    Args:
        d: TP positions relative to the LV, ``(R, K, 2)``.
        dz: Depth differences, ``(R, K)``.
        ranges: Slant ranges, ``(R, K)``.

    Returns:
        Starting corrections, ``(R, 2)``.
    """
    w = ranges**2 - dz**2 - np.sum(d * d, axis=-1)
    a = -2.0 * (d - d.mean(axis=1, keepdims=True))
    b = w - w.mean(axis=1, keepdims=True)
    ata = np.einsum("rki,rkj->rij", a, a)
    atb = np.einsum("rki,rk->ri", a, b)
    return np.asarray(np.linalg.solve(ata, atb[..., None])[..., 0])


def solve_multi_point(
    d: ArrayLike,
    ranges: ArrayLike,
    dz: ArrayLike = 0.0,
    *,
    max_iterations: int = 100,
) -> MultiPointBatch:
    """Solve a batch of multi-point corrections by Levenberg-Marquardt.

    Args:
        d: TP positions relative to the LV, shape ``(R, K, 2)`` with ``K >= 3``.
        ranges: Measured slant ranges, ``(R, K)``.
        dz: FV depth below the LV at each TP, broadcastable to ``(R, K)``.
        max_iterations: Iteration cap per procedure.

    Returns:
        The corrections.

    Raises:
        GeometryError: If fewer than three TPs are given or they are collinear.
    """
    pts = np.asarray(d, dtype=np.float64)
    rng = np.asarray(ranges, dtype=np.float64)
    if pts.shape[1] < 3:
        raise GeometryError(f"multi-point needs at least 3 TPs, got {pts.shape[1]}; use two-point")
    check_not_collinear(pts)
    depth = np.broadcast_to(np.asarray(dz, dtype=np.float64), rng.shape)
    c = linear_start(pts, depth, rng)
    res = residuals(c, pts, depth, rng)
    cost = np.sum(res.f**2, axis=-1)
    scale = np.max(np.abs(pts), axis=(1, 2)) + np.max(np.abs(rng), axis=1) + 1.0
    step_tol = STEP_ULPS * _EPS * scale
    lam = np.full(len(c), _LAMBDA0)
    done = cost <= (step_tol / scale) ** 2
    iterations = np.zeros(len(c), dtype=np.int64)
    for _ in range(max_iterations):
        if np.all(done):
            break
        active = ~done
        jtj = np.einsum("rki,rkj->rij", res.jac, res.jac)
        grad = np.einsum("rki,rk->ri", res.jac, res.f)
        damp = lam[:, None] * (np.diagonal(jtj, axis1=1, axis2=2) + _EPS)
        step = -np.linalg.solve(jtj + damp[:, :, None] * np.eye(2), grad[..., None])[..., 0]
        trial = residuals(c + step, pts, depth, rng)
        trial_cost = np.sum(trial.f**2, axis=-1)
        # Ranges of size `scale` carry rounding of eps * scale, so the cost itself is
        # only known to about 2 * sqrt(cost * K) * eps * scale; near the minimum a
        # Gauss-Newton step must not be refused for a "rise" inside that noise.
        noise = 2.0 * np.sqrt(cost * rng.shape[1]) * STEP_ULPS * _EPS * scale
        accept = active & (trial_cost < cost + noise)
        c = np.where(accept[:, None], c + step, c)
        res = Residuals(*(np.where(_expand(accept, a), t, a) for a, t in zip(res, trial, strict=True)))
        cost = np.where(accept, trial_cost, cost)
        lam = np.where(accept, lam / _LAMBDA_STEP, lam * _LAMBDA_STEP)
        iterations += active
        # Converged when an accepted step no longer moves the solution; a rejected
        # step is small only because of the damping, so it proves nothing until the
        # damping has grown past anything float64 can still resolve.
        small = np.hypot(step[:, 0], step[:, 1]) <= step_tol
        done = done | (active & accept & small) | (active & (lam > _LAMBDA_MAX))
    rms = np.sqrt(np.mean(res.f**2, axis=-1))
    return MultiPointBatch(c, rms, iterations, done, res)


def _expand(mask: BoolArray, like: FloatArray) -> BoolArray:
    return mask.reshape(mask.shape + (1,) * (like.ndim - 1))


def multi_point_correction(
    tps: ArrayLike,
    ranges_m: ArrayLike,
    *,
    depths_m: ArrayLike | None = None,
    range_sigma_m: float = 1.0,
    max_iterations: int = 100,
) -> Correction:
    """The multi-point correction for one procedure.

    Args:
        tps: FV positions relative to the LV at each TP (Eq. 14), shape ``(K, 2)``.
        ranges_m: Measured slant ranges at each TP, ``(K,)``.
        depths_m: FV depth below the LV at each TP (default 0).
        range_sigma_m: One-sigma range noise, which scales the covariance.
        max_iterations: Iteration cap.

    Returns:
        The correction; ``residual_rms_m`` is the quality figure (0 for exact
        ranges, about the range noise for a good fit, metres for a spurious one).

    Raises:
        GeometryError: If fewer than 3 TPs are given or they are collinear.
        MessageError: If a position, range or depth is not finite or a range is negative.
    """
    pts = np.atleast_2d(np.asarray(tps, dtype=np.float64))
    rng = np.atleast_1d(np.asarray(ranges_m, dtype=np.float64))
    dz = np.zeros(len(rng)) if depths_m is None else np.atleast_1d(np.asarray(depths_m, dtype=np.float64))
    if pts.shape != (len(rng), 2) or dz.shape != rng.shape:
        raise MessageError(
            f"{len(pts)} TPs, {len(rng)} ranges and {len(dz)} depths: give one range and one depth per TP"
        )
    for i, (p, r, z) in enumerate(zip(pts, rng, dz, strict=True), start=1):
        if not (np.all(np.isfinite(p)) and math.isfinite(r) and math.isfinite(z)) or r < 0.0:
            raise MessageError(
                f"TP{i} {point_text(p)}, range {float(r)!r} m, depth {float(z)!r} m: all must be finite, range >= 0"
            )
    validate.positive("range_sigma_m", range_sigma_m, "m")
    validate.int_at_least("max_iterations", max_iterations, 0)
    sol = solve_multi_point(pts[None], rng[None], dz[None], max_iterations=max_iterations)
    cov = laplace_covariance(sol.final, range_sigma_m)[0]
    return Correction(
        north=float(sol.correction[0, 0]),
        east=float(sol.correction[0, 1]),
        method="multi-point",
        consistent=bool(sol.converged[0]),
        range_gap_m=0.0,
        residual_rms_m=float(sol.residual_rms_m[0]),
        covariance=cov_tuple(cov),
        iterations=int(sol.iterations[0]),
    )

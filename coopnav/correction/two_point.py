"""Two-point correction: intersect two range circles in the LV's frame.

This is the thesis's two-TP triangulation (Eqs. 15-17, 22-24) done without its
per-configuration branches, as its future work asks. In the frame centred on
the LV's reported position, the FV was at ``d1`` and ``d2`` (Eq. 14) when it
measured true ranges ``r1`` and ``r2`` to the LV. If the relative DR error is
the constant ``c = e_LV - e_FV``, the true relative position at TP ``i`` is
``d_i - c``, so ``c`` lies on both circles ``|d_i - c| = r_i``. Of the two
intersections the one nearest the prior (zero: "the LV is where it says") is
kept, which is what the thesis's choice of layout does implicitly. Adding ``c``
to the LV's reported position corrects it (Eq. 24 with the MATLAB sign of
Eq. 23; the printed Eq. 23 has the sign reversed).

Circles that do not intersect (a spurious range can cause it) give the point
that best fits both ranges, on the line through the TPs, flagged inconsistent.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from coopnav import validate
from coopnav.correction.lsq import laplace_covariance, residuals
from coopnav.correction.result import Correction, cov_tuple
from coopnav.correction.testpoints import check_observability
from coopnav.errors import GeometryError, MessageError
from coopnav.frames import ArrayLike, BoolArray, FloatArray, left_normal
from coopnav.models import horizontal_range
from coopnav.validate import point_text

# The law of cosines divides squared ranges (relative error eps) by 2L; below
# sqrt(eps) of the geometry's scale the quotient keeps no trustworthy digits.
_MIN_BASELINE_REL = math.sqrt(float(np.finfo(np.float64).eps))


class TwoPointBatch(NamedTuple):
    """Two-point corrections for a batch of ``R`` independent procedures.

    Attributes:
        correction: The kept solution, shape ``(R, 2)``.
        alternative: The mirror solution across the baseline, ``(R, 2)``
            (equal to ``correction`` where the circles do not intersect).
        intersects: Whether the range circles intersect, ``(R,)``.
        gap_m: How far the circles miss each other (0 where they meet), ``(R,)``.
    """

    correction: FloatArray
    alternative: FloatArray
    intersects: BoolArray
    gap_m: FloatArray


def _fmt(p: FloatArray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f})"


def solve_two_point(
    d1: ArrayLike,
    d2: ArrayLike,
    r1: ArrayLike,
    r2: ArrayLike,
    dz1: ArrayLike = 0.0,
    dz2: ArrayLike = 0.0,
    prior: ArrayLike = (0.0, 0.0),
) -> TwoPointBatch:
    """Solve a batch of two-point corrections.

    Args:
        d1: TP1 positions relative to the LV, shape ``(R, 2)``.
        d2: TP2 positions relative to the LV, shape ``(R, 2)``.
        r1: Slant ranges measured at TP1, shape ``(R,)``.
        r2: Slant ranges measured at TP2, shape ``(R,)``.
        dz1: FV depth below the LV at TP1, broadcastable to ``(R,)``.
        dz2: FV depth below the LV at TP2, broadcastable to ``(R,)``.
        prior: The correction expected before the ranges, broadcastable to ``(R, 2)``.

    Returns:
        The corrections.

    Raises:
        GeometryError: If, in any procedure, the two TPs coincide.
    """
    p1 = np.atleast_2d(np.asarray(d1, dtype=np.float64))
    p2 = np.atleast_2d(np.asarray(d2, dtype=np.float64))
    proj1 = horizontal_range(np.atleast_1d(r1), dz1)
    proj2 = horizontal_range(np.atleast_1d(r2), dz2)
    h1, h2 = proj1.range_m, proj2.range_m
    base = p1 - p2
    length = np.hypot(base[..., 0], base[..., 1])
    scale = np.maximum.reduce([length, h1, h2, np.ones_like(length)])
    short = length <= _MIN_BASELINE_REL * scale
    if np.any(short):
        i = int(np.argmax(short))
        raise GeometryError(
            f"TP1 {_fmt(p1[i])} and TP2 {_fmt(p2[i])} are {length[i]:.3g} m apart: a zero-length "
            "baseline cannot fix the LV; move the test points apart"
        )
    u = base / length[..., None]
    n = left_normal(u)
    # Distance of the solution from TP2 along the baseline (Eq. 16) and across it (Eq. 17).
    x = (h2 * h2 + length * length - h1 * h1) / (2.0 * length)
    gap = np.maximum.reduce([length - h1 - h2, np.abs(h1 - h2) - length, np.zeros_like(length)])
    gap = gap + proj1.shortfall_m + proj2.shortfall_m
    intersects = gap <= 0.0
    y = np.sqrt(np.maximum(h2 * h2 - x * x, 0.0))
    foot = p2 + x[..., None] * u
    plus = foot + y[..., None] * n
    minus = foot - y[..., None] * n
    pri = np.broadcast_to(np.asarray(prior, dtype=np.float64), plus.shape)
    plus_nearer = np.sum((plus - pri) ** 2, axis=-1) <= np.sum((minus - pri) ** 2, axis=-1)
    kept = np.where(plus_nearer[..., None], plus, minus)
    other = np.where(plus_nearer[..., None], minus, plus)
    # No intersection: the point on the TP line that splits the gap evenly, which
    # minimises the squared range residuals. Circles apart: both residuals are
    # +gap/2 (midway between them); one inside the other: they are +-gap/2.
    t_apart = (length + h2 - h1) / 2.0
    t_beyond_tp1 = (h2 + h1 + length) / 2.0
    t_beyond_tp2 = (length - h1 - h2) / 2.0
    t = np.where(h2 > length + h1, t_beyond_tp1, np.where(h1 > length + h2, t_beyond_tp2, t_apart))
    nearest = p2 + t[..., None] * u
    correction = np.where(intersects[..., None], kept, nearest)
    alternative = np.where(intersects[..., None], other, nearest)
    return TwoPointBatch(correction, alternative, intersects, gap)


def _check_inputs(points: FloatArray, ranges: FloatArray, depths: FloatArray) -> None:
    for i, p in enumerate(points, start=1):
        if not np.all(np.isfinite(p)):
            raise MessageError(f"TP{i} relative position {point_text(p)} is not finite")
    for i, r in enumerate(ranges, start=1):
        if not math.isfinite(r) or r < 0.0:
            raise MessageError(f"range at TP{i} = {float(r)!r} m: a range must be finite and >= 0")
    for i, z in enumerate(depths, start=1):
        if not math.isfinite(z):
            raise MessageError(f"depth difference at TP{i} = {float(z)!r} m is not finite")


def two_point_correction(
    tp1: ArrayLike,
    tp2: ArrayLike,
    range1_m: float,
    range2_m: float,
    *,
    depth1_m: float = 0.0,
    depth2_m: float = 0.0,
    prior: ArrayLike = (0.0, 0.0),
    range_sigma_m: float = 1.0,
    warn_geometry: bool = True,
) -> Correction:
    """The two-point correction for one procedure.

    Logs a warning with the numbers when the LV (the origin of the relative
    frame) lies outside the Matos optimal area of the TP baseline (unless
    ``warn_geometry`` is False: a streaming caller counts it instead).

    Args:
        tp1: FV position relative to the LV at TP1 (Eq. 14), ``(north, east)``.
        tp2: FV position relative to the LV at TP2.
        range1_m: True (measured) slant range at TP1.
        range2_m: Measured slant range at TP2.
        depth1_m: FV depth below the LV at TP1.
        depth2_m: FV depth below the LV at TP2.
        prior: The expected correction; of the two intersections the nearer is kept.
        range_sigma_m: One-sigma range noise, which scales the covariance.
        warn_geometry: Log a warning when the geometry is outside the optimal area.

    Returns:
        The correction; ``consistent`` is False when the circles do not intersect.

    Raises:
        GeometryError: If the TPs coincide.
        MessageError: If a position, range or depth is not finite or a range is negative.
    """
    pts = np.array([np.asarray(tp1, dtype=np.float64), np.asarray(tp2, dtype=np.float64)])
    rng = np.array([range1_m, range2_m], dtype=np.float64)
    dz = np.array([depth1_m, depth2_m], dtype=np.float64)
    validate.positive("range_sigma_m", range_sigma_m, "m")
    _check_inputs(pts, rng, dz)
    sol = solve_two_point(pts[0:1], pts[1:2], rng[0:1], rng[1:2], dz[0], dz[1], prior)
    res = residuals(sol.correction, pts[None], dz[None], rng[None])
    cov = laplace_covariance(res, range_sigma_m)[0]
    intersects = bool(sol.intersects[0])
    alt = (float(sol.alternative[0, 0]), float(sol.alternative[0, 1])) if intersects else None
    return Correction(
        north=float(sol.correction[0, 0]),
        east=float(sol.correction[0, 1]),
        method="two-point",
        consistent=intersects,
        range_gap_m=float(sol.gap_m[0]),
        residual_rms_m=float(np.sqrt(np.mean(res.f[0] ** 2))),
        covariance=cov_tuple(cov),
        alternative=alt,
        observability=check_observability(pts[0], pts[1], warn=warn_geometry),
    )

"""A position fix from ranges to beacons at known positions, taken over a short stretch of DR.

Where the fixed-beacon EKF has lost its way (a DR jump, a bad start), the
newest ranges alone place the vehicle again. Over a short stretch the DR
displacement is trusted: the vehicle was at ``p + d_k`` at the ``k``-th range,
with ``d_k`` its DR displacement from the newest range's time (turned by the
filter's heading correction), so every range constrains the one unknown ``p``:
``|p + d_k - b_k| = z_k``. :func:`robust_fix` solves it globally:

1. the squared ranges minus their mean are linear in ``p`` (multilateration);
   when the beacons seen from the stretch are collinear that only gives the
   foot on their line, and the two mirror images across it are candidates too;
2. each candidate is refined by Gauss-Newton on the Cauchy cost, and the
   cheapest wins. Its covariance is the inverse Cauchy-weighted information,
   scaled by the fit's variance factor when the residuals exceed their noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopnav.frames import FloatArray
from coopnav.models.robust import cauchy

_GN_STEPS = 20
_MIN_RANGES = 3
#: Converged once a step lowers the cost by less than this fraction of it (at least 1; chi-square
#: units); public so that tests bound the fix from the same number.
COST_TOL = 1e-12


@dataclass(frozen=True, slots=True)
class Fix:
    """A robust position fix.

    Attributes:
        position: ``p`` (north, east) at the newest range's time.
        covariance: Its 2x2 covariance.
        cost: The Cauchy cost at ``p`` (chi-square units).
        inliers: Ranges within three sigmas of the fix.
    """

    position: FloatArray
    covariance: FloatArray
    cost: float
    inliers: int


def _parts(p: FloatArray, q: FloatArray, z: FloatArray, sigma: FloatArray) -> tuple[FloatArray, FloatArray]:
    rel = p - q
    rho = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
    return (z - rho) / sigma, -(rel / rho[:, None]) / sigma[:, None]


def _cost(res: FloatArray) -> float:
    return float(np.sum(cauchy(res)[0]))


def _refine(p: FloatArray, q: FloatArray, z: FloatArray, sigma: FloatArray) -> tuple[FloatArray, float]:
    res, jac = _parts(p, q, z, sigma)
    cost = _cost(res)
    for _ in range(_GN_STEPS):
        w = cauchy(res)[1]
        info = (jac * w[:, None]).T @ jac + 1e-9 * np.eye(2)
        step = -np.linalg.solve(info, (jac * w[:, None]).T @ res)
        for _half in range(10):  # halve a step that does not lower the cost
            trial = p + step
            t_res, t_jac = _parts(trial, q, z, sigma)
            t_cost = _cost(t_res)
            if t_cost <= cost:
                break
            step = step / 2.0
        else:
            break
        converged = cost - t_cost <= COST_TOL * max(cost, 1.0)
        p, res, jac, cost = trial, t_res, t_jac, t_cost
        if converged:
            break
    return p, cost


def robust_fix(beacons: FloatArray, offsets: FloatArray, range_m: FloatArray, sigma_m: FloatArray) -> Fix | None:
    """The vehicle's position at the newest range from ranges over a short stretch (module docstring).

    Args:
        beacons: Each range's beacon ``(n, 2)``.
        offsets: The vehicle's DR displacement at each range from the newest range's time ``(n, 2)``.
        range_m: Horizontal ranges ``(n,)``.
        sigma_m: Their one-sigmas ``(n,)``.

    Returns:
        The fix, or ``None`` with fewer than three ranges or no finite solution.
    """
    if len(range_m) < _MIN_RANGES:
        return None
    q = np.asarray(beacons, dtype=np.float64) - np.asarray(offsets, dtype=np.float64)
    z, sigma = np.asarray(range_m, dtype=np.float64), np.asarray(sigma_m, dtype=np.float64)
    w = 1.0 / sigma**2
    qm = (w[:, None] * q).sum(0) / w.sum()
    qq, z2 = np.sum(q * q, axis=1), z * z
    a = -2.0 * (q - qm)
    b = z2 - np.sum(w * z2) / w.sum() - (qq - np.sum(w * qq) / w.sum())
    foot = qm + np.linalg.lstsq(a * np.sqrt(w)[:, None], b * np.sqrt(w), rcond=None)[0]
    spread = ((q - qm) * w[:, None]).T @ (q - qm) / w.sum()
    axis = np.linalg.eigh(spread)[1][:, -1]
    normal = np.array([-axis[1], axis[0]])
    along = qm + axis * float((foot - qm) @ axis)
    height = float(np.median(np.sqrt(np.maximum(z2 - np.sum((along - q) ** 2, axis=1), 0.0))))
    best: tuple[FloatArray, float] | None = None
    for start in (foot, along + normal * height, along - normal * height):
        p, cost = _refine(np.asarray(start, dtype=np.float64), q, z, sigma)
        if np.all(np.isfinite(p)) and np.isfinite(cost) and (best is None or cost < best[1]):
            best = (p, cost)
    if best is None:
        return None
    p, cost = best
    res, jac = _parts(p, q, z, sigma)
    wts = cauchy(res)[1]
    info = (jac * wts[:, None]).T @ jac
    if not np.all(np.isfinite(info)) or np.linalg.cond(info) > 1e12:
        return None
    factor = max(1.0, float(np.sum(wts * res**2)) / max(len(z) - 2, 1))
    cov = np.asarray(np.linalg.inv(info) * factor, dtype=np.float64)
    return Fix(p, cov, cost, int(np.sum(np.abs(res) <= 3.0)))

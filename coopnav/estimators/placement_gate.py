"""When a window of ranges has settled the rigid placement of the LV's track: the delayed start's gate.

A global start (:mod:`coopnav.estimators.hypotheses`) places the LV's DR track
by a shift and a rotation. Ranges measure the distance between the vehicles, so
on a straight run with the FV astern every line of sight is parallel to the
LV's track and the rotation, which moves the LV sideways by its distance from
its origin, is decided only by the prior. A placement made then picks one point
of a curved valley of the cost (the range ring bent across the track); the
Gaussian linearised there reads the ring's tilt at that point as information
and claims a sideways sigma of a few metres for an error of fifteen (the ftl
Monte Carlo's missions 8 and 20: the graph placed from six ranges of the first
leg, sideways error 15.7 m against a 2.9 m sigma, and held that wrong rotation
for the whole mission).

The gate: the window settles the placement once the one-sigma of the LV's
position at each of its ranges that the ranges and the prior leave, along its
most uncertain direction and linearised at the prior's mean (where the lines of
sight are what the tracks say, not what a candidate placement makes of them), is
small enough for a linearisation to hold: across a range of length ``r`` an offset ``d`` changes it by ``d^2 / (2 r)``,
so at every range the spread must keep that within ``fraction`` of its sigma (the rule
:mod:`coopnav.estimators.graph.relinearize` relinearises by).
"""

from __future__ import annotations

import numpy as np

from coopnav import validate
from coopnav.estimators.placement import RangeWindow
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior

#: Lines of sight shorter than this have no direction (coincident DR positions).
_COINCIDENT_M = 1e-9


def placement_covariance(window: RangeWindow, prior: DriftPrior) -> FloatArray:
    """The covariance of ``(u_n, u_e, phi)`` from the window's ranges and the prior, at the prior's mean.

    Args:
        window: The ranges with both DR positions.
        prior: The shift's and rotation's prior (zero mean).

    Returns:
        Shape ``(3, 3)``.
    """
    rel = window.lv - window.fv
    u = rel / np.maximum(np.hypot(rel[:, 0], rel[:, 1]), _COINCIDENT_M)[:, None]
    arm = window.lv - window.origin
    # d(LV position) / d(phi) at phi = 0: the arm turned a quarter turn.
    turn = u[:, 0] * -arm[:, 1] + u[:, 1] * arm[:, 0]
    jac = np.column_stack([u, turn]) / window.sigma_m[:, None]
    sig = np.array([prior.offset_sigma_m, prior.offset_sigma_m, prior.heading_offset_sigma])
    return np.asarray(np.linalg.inv(jac.T @ jac + np.diag(1.0 / sig**2)))


def largest_sigmas(window: RangeWindow, prior: DriftPrior) -> FloatArray:
    """The one-sigma of the LV position at each range along its most uncertain direction (m).

    The largest, not the one across that range's line of sight: the placement moves the
    whole track, and the next ranges may look from any side.

    Args:
        window: The ranges with both DR positions.
        prior: The placement's prior.

    Returns:
        Shape ``(n,)`` (:func:`placement_covariance` carried to each LV position).
    """
    position = position_covariances(placement_covariance(window, prior), window.lv - window.origin)
    return np.asarray(np.sqrt(np.maximum(np.linalg.eigvalsh(position)[:, -1], 0.0)))


def position_covariances(cov: FloatArray, arm: FloatArray) -> FloatArray:
    """A placement covariance of ``(u_n, u_e, phi)`` carried to LV DR positions ``arm`` from the origin.

    Args:
        cov: Shape ``(3, 3)`` (:func:`placement_covariance`).
        arm: The positions minus the LV's DR origin, ``(n, 2)``.

    Returns:
        The 2x2 covariance of the LV position at each, ``(n, 2, 2)``.
    """
    lever = np.zeros((len(arm), 2, 3))
    lever[:, 0, 0] = lever[:, 1, 1] = 1.0
    lever[:, 0, 2], lever[:, 1, 2] = -arm[:, 1], arm[:, 0]
    return np.asarray(np.einsum("nij,jk,nlk->nil", lever, cov, lever))


def settled(window: RangeWindow, prior: DriftPrior, fraction: float) -> bool:
    """Whether the window's ranges have settled the placement (module docstring).

    Args:
        window: The ranges with both DR positions (at least one).
        prior: The placement's prior.
        fraction: The share of the newest range's sigma its curvature may mispredict (0 < f <= 1).

    Returns:
        ``largest_sigma**2 / (2 r) <= fraction * sigma_r`` at every range of the window.
    """
    f = validate.in_range("fraction", fraction, 1e-6, 1.0)
    sigma = largest_sigmas(window, prior)
    return bool(np.all(sigma**2 <= 2.0 * f * window.sigma_m * window.range_m))


def at_least(cov: FloatArray, floor: FloatArray) -> FloatArray:
    """The smallest-growth 2x2 covariance at least ``cov`` and at least ``floor`` along every direction.

    Whitened by ``cov`` (its Cholesky factor ``L``), ``floor`` is ``L M L^T`` with ``M``'s
    eigenvalues ``lambda``; raising each below 1 to 1 gives ``L V max(lambda, 1) V^T L^T``,
    which equals ``cov`` along every direction ``floor`` does not exceed it.

    Args:
        cov: Shape ``(2, 2)``, positive definite.
        floor: Shape ``(2, 2)``, positive semi-definite.

    Returns:
        Shape ``(2, 2)``.
    """
    low = np.linalg.cholesky((cov + cov.T) / 2.0)
    inv = np.linalg.inv(low)
    lam, vec = np.linalg.eigh(inv @ ((floor + floor.T) / 2.0) @ inv.T)
    out = low @ vec @ np.diag(np.maximum(lam, 1.0)) @ vec.T @ low.T
    return np.asarray((out + out.T) / 2.0)

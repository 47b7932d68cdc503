"""The Cramer-Rao bound on the relative correction under the linear drift model.

With ``c(t) = M(t) theta`` (:mod:`coopnav.models.drift`) and ranges
``r_k = |d_k - M_k theta| + n_k``, ``n_k ~ N(0, sigma_k^2)``, the Fisher
information of ``theta`` is ``J = sum_k g_k g_k^T / sigma_k^2 + P^-1`` with
``g_k = d r_k / d theta`` at the true ``theta`` and ``P`` the prior's diagonal
covariance. No unbiased estimator of ``c`` beats ``M J^-1 M^T``; a smoother
using every range is bounded by :func:`smoothing_bound`, a filter using only the
ranges so far by :func:`filtering_bound` (the posterior-CRLB recursion of
Tichavsky, Muravchik and Nehorai, 1998). Pure math: no I/O, no simulator.

The ranges' geometry is :mod:`coopnav.crlb.geometry`; the bounds along a pair of DR
tracks and the compass-bias-only bound are :mod:`coopnav.crlb.tracks`.
"""

from __future__ import annotations

import logging

import numpy as np

from coopnav import validate
from coopnav.crlb.geometry import N_C, N_THETA, RangeGeometry
from coopnav.errors import ConfigError
from coopnav.frames import ArrayLike, FloatArray
from coopnav.models.drift import DriftPrior, range_from_theta

_LOG = logging.getLogger(__name__)

# Information directions weaker than this fraction of the strongest (after
# scaling J to a unit diagonal) are treated as absent: inverting them would give
# variances made of rounding error, not of geometry.
_RCOND = 1e-12


def _theta(theta_true: ArrayLike) -> FloatArray:
    th = np.asarray(theta_true, dtype=np.float64)
    if th.shape != (N_THETA,) or not np.all(np.isfinite(th)):
        raise ConfigError(f"theta_true={th.tolist()!r}: give 4 finite numbers (a_L, b_L, a_F, b_F)")
    return th


def prior_information(prior: DriftPrior | None) -> FloatArray:
    """The prior's information on ``theta``: ``diag(1 / theta_sigma^2)``, zero without a prior.

    The prior's ``origin_sigma_m`` is not used: ``theta`` has no offset
    state (the relative position at the DR origins is taken as known).

    Args:
        prior: The drift prior, or None for none.

    Returns:
        Shape ``(4, 4)``.
    """
    if prior is None:
        return np.zeros((N_THETA, N_THETA))
    return np.diag(1.0 / np.square(np.asarray(prior.theta_sigma, dtype=np.float64)))


def range_jacobians(theta_true: ArrayLike, geometry: RangeGeometry) -> FloatArray:
    """``g_k = d r_k / d theta`` at the true ``theta`` (from :func:`~coopnav.models.drift.range_from_theta`).

    Args:
        theta_true: True drift parameters, ``(4,)``.
        geometry: The ranges.

    Returns:
        Shape ``(K, 4)``.
    """
    th = _theta(theta_true)
    return np.asarray(range_from_theta(th, geometry.d, geometry.m, geometry.dz).d_a).reshape(-1, N_THETA)


def fisher_information(theta_true: ArrayLike, geometry: RangeGeometry, prior: DriftPrior | None) -> FloatArray:
    """Fisher information of ``theta``: ``sum_k g_k g_k^T / sigma_k^2`` plus the prior's.

    Args:
        theta_true: True drift parameters, ``(4,)``.
        geometry: The ranges.
        prior: The drift prior, or None.

    Returns:
        Shape ``(4, 4)``.
    """
    g = range_jacobians(theta_true, geometry)
    weighted = g / np.square(geometry.sigma)[:, None]
    return np.asarray(weighted.T @ g) + prior_information(prior)


def bound_from_information(information: ArrayLike, m_query: ArrayLike) -> FloatArray:
    """``M J^-1 M^T``: the bound on ``c = M theta`` given the information ``J``.

    ``J`` is scaled to a unit diagonal, checked for rank, Cholesky-factored and
    solved against (never inverted). A singular ``J`` (no information in some
    direction of ``theta``) gives a covariance of ``inf`` everywhere, never NaN.

    Args:
        information: ``J``, shape ``(n, n)`` (``n = 4`` for ``theta``), symmetric PSD.
        m_query: Map from the parameters to ``c`` at the query, ``S + (2, n)``.

    Returns:
        Shape ``S + (2, 2)``.
    """
    j = np.asarray(information, dtype=np.float64)
    m = np.asarray(m_query, dtype=np.float64)
    n = j.shape[0] if j.ndim == 2 else -1
    if j.shape != (n, n) or m.shape[-2:] != (N_C, n):
        raise ConfigError(f"information {j.shape}, m_query {m.shape}: expected (n, n) and (..., 2, n)")
    infinite = np.full((*m.shape[:-2], N_C, N_C), np.inf)
    j = 0.5 * (j + j.T)
    diag = np.diag(j)
    if not np.all(np.isfinite(j)) or np.any(diag <= 0.0):
        _LOG.debug("no information on some drift parameter (diag %s): bound is infinite", diag)
        return infinite
    scale = 1.0 / np.sqrt(diag)
    j_unit = j * np.outer(scale, scale)
    eig = np.linalg.eigvalsh(j_unit)
    if eig[0] <= _RCOND * eig[-1]:
        _LOG.debug("information singular (scaled eigenvalues %s): bound is infinite", eig)
        return infinite
    chol = np.linalg.cholesky(j_unit)
    # X = L^-1 (M S)^T, so that M J^-1 M^T = X^T X: symmetric PSD by construction.
    x = np.linalg.solve(chol, np.swapaxes(m * scale, -1, -2))
    return np.asarray(np.einsum("...ki,...kj->...ij", x, x))


def smoothing_bound(
    theta_true: ArrayLike, geometry: RangeGeometry, m_query: ArrayLike, prior: DriftPrior | None
) -> FloatArray:
    """The bound on ``c`` at the query time(s) for an estimator using every range.

    Args:
        theta_true: True drift parameters, ``(4,)``.
        geometry: The ranges.
        m_query: Drift matrix at the query time, ``(2, 4)``, or ``(Q, 2, 4)``.
        prior: The drift prior, or None.

    Returns:
        ``(2, 2)`` or ``(Q, 2, 2)`` covariance (m^2); ``inf`` if ``theta`` is not determined.
    """
    return bound_from_information(fisher_information(theta_true, geometry, prior), m_query)


def filtering_bound(
    theta_true: ArrayLike,
    geometry: RangeGeometry,
    prior: DriftPrior | None,
    walk_per_sqrt_s: float = 0.0,
    t_prior: float | None = None,
) -> list[FloatArray]:
    """The posterior CRLB on ``c`` at each range time, for a filter using the ranges so far.

    For ``theta_k = theta_{k-1} + w_k``, ``w_k ~ N(0, q_k I)``, ``q_k = walk^2 dt_k``:
    ``J_k = (J_{k-1}^-1 + q_k I)^-1 + g_k g_k^T / sigma_k^2`` from the prior's
    information. The prediction is computed as ``(I + q J)^-1 J``, which needs
    no inverse of ``J`` (it may be singular before the first ranges) and is
    skipped exactly when ``q = 0``, so that the last bound then equals the
    smoothing bound. Jacobians are taken at ``theta_true`` throughout (the
    recursion's expectation over walk trajectories is evaluated on this one).

    Args:
        theta_true: True drift parameters, ``(4,)``.
        geometry: The ranges, in non-decreasing time order.
        prior: The drift prior (information at ``t_prior``), or None.
        walk_per_sqrt_s: Random-walk density of each parameter (1/sqrt(s), >= 0).
        t_prior: Time the prior holds at (default: the first range's time).

    Returns:
        One ``(2, 2)`` covariance per range (m^2), ``inf`` while ``theta`` is undetermined.

    Raises:
        ConfigError: If the times decrease or the walk is negative.
    """
    walk = validate.non_negative("walk_per_sqrt_s", walk_per_sqrt_s, "1/sqrt(s)")
    g = range_jacobians(theta_true, geometry)
    t = geometry.t
    first = float(t[0]) if len(geometry) else 0.0
    start = first if t_prior is None else validate.finite("t_prior", t_prior, "s")
    steps = np.diff(np.concatenate([[start], t]))
    if np.any(steps < 0.0):
        raise ConfigError("filtering_bound: range times (after t_prior) must be non-decreasing; sort the ranges")
    info = prior_information(prior)
    eye = np.eye(N_THETA)
    bounds: list[FloatArray] = []
    for k in range(len(geometry)):
        q = walk * walk * float(steps[k])
        if q > 0.0:
            predicted = np.linalg.solve(eye + q * info, info)
            info = 0.5 * (predicted + predicted.T)
        info = info + np.outer(g[k], g[k]) / float(geometry.sigma[k]) ** 2
        bounds.append(bound_from_information(info, geometry.m[k]))
    return bounds


def crlb_rmse_m(cov: ArrayLike) -> FloatArray:
    """Horizontal RMSE bound ``sqrt(trace(cov))`` (m).

    Args:
        cov: Covariance(s), ``S + (2, 2)``.

    Returns:
        Shape ``S`` (a 0-d array for one covariance; ``float()`` it).
    """
    c = np.asarray(cov, dtype=np.float64)
    return np.asarray(np.sqrt(np.trace(c, axis1=-2, axis2=-1)))

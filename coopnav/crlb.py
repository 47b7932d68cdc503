"""The Cramer-Rao bound on the relative correction under the linear drift model.

With ``c(t) = M(t) theta`` (:mod:`coopnav.models.drift`) and ranges
``r_k = |d_k - M_k theta| + n_k``, ``n_k ~ N(0, sigma_k^2)``, the Fisher
information of ``theta`` is ``J = sum_k g_k g_k^T / sigma_k^2 + P^-1`` with
``g_k = d r_k / d theta`` at the true ``theta`` and ``P`` the prior's diagonal
covariance. No unbiased estimator of ``c`` beats ``M J^-1 M^T``; a smoother
using every range is bounded by :func:`smoothing_bound`, a filter using only the
ranges so far by :func:`filtering_bound` (the posterior-CRLB recursion of
Tichavsky, Muravchik and Nehorai, 1998). Pure math: no I/O, no simulator.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.frames import ArrayLike, FloatArray
from coopnav.models.drift import DriftPrior, drift_matrix, range_from_theta

_LOG = logging.getLogger(__name__)

N_THETA = 4
"""Drift parameters ``(a_L, b_L, a_F, b_F)``."""
_N_C = 2
# Information directions weaker than this fraction of the strongest (after
# scaling J to a unit diagonal) are treated as absent: inverting them would give
# variances made of rounding error, not of geometry.
_RCOND = 1e-12


@dataclass(frozen=True, slots=True, eq=False)
class RangeGeometry:
    """Where the ``K`` ranges were taken, in DR terms: all a bound needs besides ``theta``.

    Arrays are copied and made read-only. ``eq=False``: arrays have no single
    truth value, so instances compare (and hash) by identity.

    Attributes:
        t: Range times (s), shape ``(K,)``.
        d: FV minus LV DR position at each range (m), ``(K, 2)``.
        m: Drift matrices there (:func:`~coopnav.models.drift.drift_matrix`), ``(K, 2, 4)``.
        dz: FV minus LV depth (m), ``(K,)``.
        sigma: One-sigma range noise (m, > 0), ``(K,)``.
    """

    t: FloatArray
    d: FloatArray
    m: FloatArray
    dz: FloatArray
    sigma: FloatArray

    def __post_init__(self) -> None:
        k = np.asarray(self.t).reshape(-1).shape[0]
        shapes = {"t": (k,), "d": (k, 2), "m": (k, _N_C, N_THETA), "dz": (k,), "sigma": (k,)}
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != shape:
                raise ConfigError(f"RangeGeometry.{name} has shape {arr.shape}; expected {shape} for {k} ranges")
            if not np.all(np.isfinite(arr)):
                raise ConfigError(f"RangeGeometry.{name} holds non-finite values; drop or repair those ranges")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(self.sigma <= 0.0):
            raise ConfigError(f"RangeGeometry.sigma min {float(np.min(self.sigma))!r} m; every sigma must be > 0")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def subset(self, index: slice | ArrayLike) -> RangeGeometry:
        """The geometry of some of the ranges.

        Args:
            index: Anything that indexes the first axis (slice, mask, integers).

        Returns:
            A new geometry.
        """
        idx = index if isinstance(index, slice) else np.asarray(index)
        return RangeGeometry(self.t[idx], self.d[idx], self.m[idx], self.dz[idx], self.sigma[idx])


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
    if j.shape != (n, n) or m.shape[-2:] != (_N_C, n):
        raise ConfigError(f"information {j.shape}, m_query {m.shape}: expected (n, n) and (..., 2, n)")
    infinite = np.full((*m.shape[:-2], _N_C, _N_C), np.inf)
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


def geometry_from_tracks(
    t: ArrayLike,
    fv_dr: ArrayLike,
    lv_dr: ArrayLike,
    fv_origin: ArrayLike,
    lv_origin: ArrayLike,
    dz: ArrayLike,
    sigma: ArrayLike,
) -> RangeGeometry:
    """Build the geometry from both vehicles' DR positions at the range times.

    Args:
        t: Range times (s), ``(K,)``.
        fv_dr: The FV's DR ``(north, east)`` at those times, ``(K, 2)``.
        lv_dr: The LV's, ``(K, 2)``.
        fv_origin: The FV's DR origin, ``(2,)``.
        lv_origin: The LV's DR origin, ``(2,)``.
        dz: FV minus LV depth, scalar or ``(K,)``.
        sigma: Range sigmas, scalar or ``(K,)``.

    Returns:
        The geometry.
    """
    tt = np.asarray(t, dtype=np.float64).reshape(-1)
    fv = np.asarray(fv_dr, dtype=np.float64).reshape(-1, 2)
    lv = np.asarray(lv_dr, dtype=np.float64).reshape(-1, 2)
    m = drift_matrix(lv - np.asarray(lv_origin, dtype=np.float64), fv - np.asarray(fv_origin, dtype=np.float64))
    k = tt.shape[0]
    return RangeGeometry(tt, fv - lv, m, np.broadcast_to(dz, (k,)), np.broadcast_to(sigma, (k,)))


@dataclass(frozen=True, slots=True, eq=False)
class TrackBound:
    """The bounds at every range time of a pair of tracks.

    Attributes:
        geometry: The ranges.
        smoothing: Smoothing bound at each range time (all ranges used), ``(K, 2, 2)``.
        filtering: Filtering bound at each range time (ranges so far), ``(K, 2, 2)``.
    """

    geometry: RangeGeometry
    smoothing: FloatArray
    filtering: FloatArray


def bound_from_tracks(
    t: ArrayLike,
    fv_dr: ArrayLike,
    lv_dr: ArrayLike,
    fv_origin: ArrayLike,
    lv_origin: ArrayLike,
    dz: ArrayLike,
    sigma: ArrayLike,
    theta_true: ArrayLike,
    prior: DriftPrior | None = None,
    walk_per_sqrt_s: float = 0.0,
) -> TrackBound:
    """Both bounds at every range time, from DR tracks (see :func:`geometry_from_tracks`).

    Only DR positions enter: the bound needs the true ``theta``, never the true tracks.

    Args:
        t: Range times (s), ``(K,)``, non-decreasing.
        fv_dr: The FV's DR ``(north, east)`` at those times, ``(K, 2)``.
        lv_dr: The LV's, ``(K, 2)``.
        fv_origin: The FV's DR origin, ``(2,)``.
        lv_origin: The LV's DR origin, ``(2,)``.
        dz: FV minus LV depth, scalar or ``(K,)``.
        sigma: Range sigmas, scalar or ``(K,)``.
        theta_true: True drift parameters, ``(4,)``.
        prior: The drift prior, or None.
        walk_per_sqrt_s: Random walk of ``theta`` for the filtering bound.

    Returns:
        The geometry and both bounds.
    """
    geo = geometry_from_tracks(t, fv_dr, lv_dr, fv_origin, lv_origin, dz, sigma)
    smooth = smoothing_bound(theta_true, geo, geo.m, prior)
    filt = filtering_bound(theta_true, geo, prior, walk_per_sqrt_s)
    filtering = np.stack(filt) if filt else np.zeros((0, _N_C, _N_C))
    return TrackBound(geo, smooth, filtering)


def bias_only_bound(
    lv_bias_rad: float,
    fv_bias_rad: float,
    geometry: RangeGeometry,
    m_query: ArrayLike,
    bias_sigma_rad: float | None,
) -> FloatArray:
    """The smoothing bound when each vehicle's DR error is a compass bias alone.

    With no speed scale error ``theta`` lies on the rotation circle:
    ``(a, b) = (cos(beta) - 1, -sin(beta))`` for each vehicle, two parameters in
    all. The information is the four-parameter one mapped through
    ``G = d theta / d beta``; the bound on ``c`` is ``(M G) J_beta^-1 (M G)^T``.
    A free ``a`` (the scale) would make the bound looser than any estimator
    that, like the factor graph, knows the track only turns.

    Args:
        lv_bias_rad: The LV's true compass bias (measured minus true heading).
        fv_bias_rad: The FV's.
        geometry: The ranges.
        m_query: Drift matrix at the query time, ``(2, 4)`` or ``(Q, 2, 4)``.
        bias_sigma_rad: One-sigma prior of each bias, or None for no prior.

    Returns:
        ``(2, 2)`` or ``(Q, 2, 2)`` covariance; ``inf`` where the biases are not determined.
    """
    theta = np.array([math.cos(lv_bias_rad) - 1.0, -math.sin(lv_bias_rad),
                      math.cos(fv_bias_rad) - 1.0, -math.sin(fv_bias_rad)])  # fmt: skip
    g = np.zeros((N_THETA, 2))
    g[0:2, 0] = (-math.sin(lv_bias_rad), -math.cos(lv_bias_rad))
    g[2:4, 1] = (-math.sin(fv_bias_rad), -math.cos(fv_bias_rad))
    info = g.T @ fisher_information(theta, geometry, None) @ g
    if bias_sigma_rad is not None:
        info = info + np.eye(2) / bias_sigma_rad**2
    m = np.asarray(m_query, dtype=np.float64)
    return bound_from_information(info, m @ g)

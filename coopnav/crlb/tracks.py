"""Cramer-Rao bounds along a pair of DR tracks, and the bound when the DR error is a compass bias alone."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav.crlb.geometry import N_C, N_THETA, RangeGeometry, geometry_from_tracks
from coopnav.crlb.information import bound_from_information, filtering_bound, fisher_information, smoothing_bound
from coopnav.frames import ArrayLike, FloatArray
from coopnav.models.drift import DriftPrior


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
    filtering = np.stack(filt) if filt else np.zeros((0, N_C, N_C))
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

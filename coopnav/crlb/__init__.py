"""The Cramer-Rao bound on the relative correction under the linear drift model.

With ``c(t) = M(t) theta`` (:mod:`coopnav.models.drift`) and ranges
``r_k = |d_k - M_k theta| + n_k``, ``n_k ~ N(0, sigma_k^2)``, the Fisher
information of ``theta`` is ``J = sum_k g_k g_k^T / sigma_k^2 + P^-1`` with
``g_k = d r_k / d theta`` at the true ``theta`` and ``P`` the prior's diagonal
covariance. No unbiased estimator of ``c`` beats ``M J^-1 M^T``; a smoother
using every range is bounded by :func:`smoothing_bound`, a filter using only the
ranges so far by :func:`filtering_bound` (the posterior-CRLB recursion of
Tichavsky, Muravchik and Nehorai, 1998). Pure math: no I/O, no simulator.

Three modules: :mod:`~coopnav.crlb.geometry` (the ranges), :mod:`~coopnav.crlb.information`
(the Fisher information and the bounds from it) and :mod:`~coopnav.crlb.tracks` (the bounds
along a pair of DR tracks, and with a compass bias alone); their names are re-exported here.
"""

from coopnav.crlb.geometry import N_THETA, RangeGeometry, geometry_from_tracks
from coopnav.crlb.information import (
    bound_from_information,
    crlb_rmse_m,
    filtering_bound,
    fisher_information,
    prior_information,
    range_jacobians,
    smoothing_bound,
)
from coopnav.crlb.tracks import TrackBound, bias_only_bound, bound_from_tracks

__all__ = [
    "N_THETA",
    "RangeGeometry",
    "TrackBound",
    "bias_only_bound",
    "bound_from_information",
    "bound_from_tracks",
    "crlb_rmse_m",
    "filtering_bound",
    "fisher_information",
    "geometry_from_tracks",
    "prior_information",
    "range_jacobians",
    "smoothing_bound",
]

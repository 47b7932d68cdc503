"""The Cramer-Rao bound on the relative correction under the linear drift model.

No unbiased estimator of the correction beats it: the floor every estimator is
measured against. Three modules: :mod:`~coopnav.crlb.geometry` (the ranges),
:mod:`~coopnav.crlb.information` (the Fisher information and the smoothing and
filtering bounds from it, with the model written out) and
:mod:`~coopnav.crlb.tracks` (the bounds along a pair of DR tracks, and with a
compass bias alone); their names are re-exported here. Pure math: no I/O, no
simulator.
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

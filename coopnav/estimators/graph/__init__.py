"""The factor graph of odometry and range factors: one core, a two-vehicle view and a fleet view.

:mod:`~coopnav.estimators.graph.core` holds the chains, priors, factors and
range unknowns; :mod:`~coopnav.estimators.graph.solvers` the batch solver and
the choice of one solver per mode, whose incremental ones are
:mod:`~coopnav.estimators.graph.isam2` and :mod:`~coopnav.estimators.graph.fixed_lag`;
:class:`PairGraph` and :class:`FleetGraph` decide which messages make which
factors and what comes out.
"""

from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.fleet import FleetGraph, FleetSolution
from coopnav.estimators.graph.pair import PairGraph

__all__ = ["FleetGraph", "FleetSolution", "GraphConfig", "PairGraph"]

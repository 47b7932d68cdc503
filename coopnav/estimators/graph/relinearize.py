"""When iSAM2 relinearises a variable: a threshold per variable type, derived from the graph's noise.

iSAM2 keeps each factor linearised at the values of its last relinearisation and
relinearises a variable (with every factor on it) only once its estimate has
moved past a threshold from there. One threshold for every variable (the former
1 cm / 0.01 rad) was far below what the factors need: once the odometry scale
errors are unknowns (:mod:`coopnav.estimators.graph.scaled_odometry`) a change of
``s`` moves every later node by ``ds`` times its distance travelled, so nearly
every node crossed 1 cm at every update and iSAM2 relinearised nearly every
factor, each scaled odometry factor a Python call (``coopnav bench speed``:
iSAM2's p50 per range 60-96 ms against 5.8 ms before the scale unknowns).

A variable needs relinearising when the linearisation made at its old value would
mispredict a factor's error by a fraction :data:`FRACTION` of that factor's sigma:

* **Node position** (m, each body axis), the smaller of two bounds. Curvature: a
  range of length ``r`` whose end moves by ``d`` across the line of sight changes by
  ``d^2 / (2 r)`` to second order, which the linearisation misses; at the smallest
  range :data:`MIN_RANGE_M` and the smallest range sigma ``sigma_r`` that reaches
  ``FRACTION * sigma_r`` at ``d = sqrt(2 FRACTION sigma_r MIN_RANGE_M)``. Robust
  weights: a range's kernel weight is fixed at its linearisation, and a residual
  ``u`` (in sigmas) that moves by ``du`` changes a Cauchy or Huber weight of width
  ``k`` by at most the fraction ``du / k``; relinearising once that reaches
  :data:`WEIGHT_CHANGE` gives ``d = WEIGHT_CHANGE k sigma_r`` (no bound without a
  kernel). Odometry is linear in the node positions at fixed headings, so the
  ranges alone bound it.
* **Node heading** (rad): a DR increment of length ``L`` turned by ``dtheta`` moves
  its end by ``L dtheta`` to first order and ``L dtheta^2 / 2`` to second; the
  increment's sigma is ``q L`` (``q`` the smallest along- or cross-track fraction of
  any vehicle's :class:`~coopnav.estimators.parts.OdometryNoise`), so
  ``dtheta = sqrt(2 FRACTION q)``, whatever the lever arm ``L``.
* **Odometry scale error** ``s``: the increment is ``c = 1 / (1 + s)`` times the DR
  one, whose second-order term in ``ds`` is ``c'' ds^2 L / 2 = ds^2 L`` at ``|s| << 1``;
  against the along-track sigma ``q_along L``, ``ds = sqrt(FRACTION q_along)``. The
  distance to the furthest node does not enter: a change of ``s`` moves the far
  nodes, and those relinearise by their own thresholds; the scale factor's own
  Jacobians are the DR increments, which no node's position changes.
* **Beacon positions** (m): as node positions.
* **Range biases and scales**: their factors are linear in them at fixed positions;
  kept at the former :data:`RANGE_UNKNOWN_THRESHOLD`.

Measured on the speed bench's 0.5 h log and the foreign bench's logs (the
numbers are in the change's commit message and ``benchmarks/results``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gtsam
import numpy as np

from coopnav import validate
from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.keys import BEACON_CHR, ODOMETRY_SCALE_CHR, POSE_CHR, RANGE_UNKNOWN_CHR

#: Relinearise once the old linearisation mispredicts a factor's error by this fraction of its sigma:
#: a tenth moves the solution by about a tenth of its own sigma, well inside its noise.
FRACTION = 0.1
#: Relinearise a range once its robust weight may be this fraction off (the weights are refreshed at
#: each relinearisation, as iteratively reweighted least squares does; measured: a Huber graph's
#: answer to one gross range moved 0.12 m at this, 0.17 m at about twice it, 0.08 m at the
#: former 1 cm everywhere; ``test_pair`` allows 0.15 m).
WEIGHT_CHANGE = 0.25
#: The smallest range expected (m): two vehicles, or a vehicle and a beacon, are not closer than
#: about a hull's length.
MIN_RANGE_M = 1.0
#: Range biases (m) and range scales: the former threshold, which their linear factors never strain.
RANGE_UNKNOWN_THRESHOLD = 0.01


@dataclass(frozen=True, slots=True)
class Thresholds:
    """iSAM2's relinearisation thresholds per variable type (see the module docstring).

    Attributes:
        position_m: A node's or a beacon's position, each axis (m).
        heading_rad: A node's heading (rad).
        odometry_scale: A vehicle's odometry scale error.
        range_unknown: A range bias (m) or range scale.
    """

    position_m: float
    heading_rad: float
    odometry_scale: float
    range_unknown: float = RANGE_UNKNOWN_THRESHOLD

    def __post_init__(self) -> None:
        for name in ("position_m", "heading_rad", "odometry_scale", "range_unknown"):
            validate.positive(name, getattr(self, name), "")

    def threshold_map(self) -> gtsam.ISAM2ThresholdMap:
        """GTSAM's map from key character to a per-dimension threshold (every type the graph makes)."""
        out = gtsam.ISAM2ThresholdMap()
        out.insert((POSE_CHR, np.array([self.position_m, self.position_m, self.heading_rad])))
        out.insert((ODOMETRY_SCALE_CHR, np.array([self.odometry_scale])))
        out.insert((RANGE_UNKNOWN_CHR, np.array([self.range_unknown])))
        out.insert((BEACON_CHR, np.array([self.position_m, self.position_m])))
        return out


def thresholds(config: GraphConfig, range_sigma_m: float) -> Thresholds:
    """The thresholds of a graph whose smallest range sigma is ``range_sigma_m``.

    Args:
        config: The graph's settings (its odometry noise, every vehicle's).
        range_sigma_m: The smallest one-sigma of its ranges (m).

    Returns:
        The thresholds.
    """
    validate.positive("range_sigma_m", range_sigma_m, "m")
    noises = (config.odometry, *config.odometry_by_vehicle.values())
    along = min(n.along_sigma_frac for n in noises)
    either = min(along, *(n.cross_sigma_frac for n in noises))
    curvature = math.sqrt(2.0 * FRACTION * range_sigma_m * MIN_RANGE_M)
    weights = math.inf if config.robust.kind == "none" else WEIGHT_CHANGE * config.robust.k * range_sigma_m
    return Thresholds(
        position_m=min(curvature, weights),
        heading_rad=math.sqrt(2.0 * FRACTION * either),
        odometry_scale=math.sqrt(FRACTION * along),
    )

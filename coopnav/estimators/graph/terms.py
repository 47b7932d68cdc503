"""What each odometry and range factor was made from, so it can be made again with other noise.

The batch graph records one term per factor, in the solver's order
(:attr:`~coopnav.estimators.graph.core.PoseGraph.terms`): an odometry factor's
DR increment before the scale correction, the distance and time it spans; a
range's ends, keys and stated sigma; any other factor (priors) as itself. With
another config (calibrated sigmas, an odometry scale) :func:`remade` makes every
factor again exactly as :class:`~coopnav.estimators.graph.core.PoseGraph` would
have from the records, without re-reading them, re-solving the checkpoints or
searching the branches again (:mod:`coopnav.estimators.graph.calibrate`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gtsam

from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.factors import needs_custom, odometry_sigmas, range_factor, range_noise
from coopnav.estimators.graph.profile import UnknownRange


@dataclass(frozen=True, slots=True)
class OdometryTerm:
    """A ``BetweenFactorPose2`` of a vehicle's DR increment.

    Attributes:
        vehicle: Whose chain.
        keys: The two nodes.
        increment: The DR increment ``(x, y, theta)`` in the first node's frame, unscaled.
        distance_m: The DR distance it spans.
        dt_s: The time it spans.
        extra_m: Extra position sigma (a status-report track).
    """

    vehicle: str
    keys: tuple[int, int]
    increment: tuple[float, float, float]
    distance_m: float
    dt_s: float
    extra_m: float

    def noise(self, cfg: GraphConfig) -> Any:
        """The increment's (along, across, heading) noise model under a config (its vehicle's noise)."""
        sigmas = odometry_sigmas(cfg.odometry_of(self.vehicle), self.distance_m, self.dt_s, self.extra_m)
        return gtsam.noiseModel.Diagonal.Sigmas(sigmas)

    def factor(self, cfg: GraphConfig) -> Any:
        """The factor under a config (its vehicle's noise and scale)."""
        scale = 1.0 + cfg.scale_of(self.vehicle)
        x, y, theta = self.increment
        return gtsam.BetweenFactorPose2(*self.keys, gtsam.Pose2(x / scale, y / scale, theta), self.noise(cfg))


@dataclass(frozen=True, slots=True)
class RangeTerm:
    """A range factor.

    Attributes:
        ends: The two ends' names (the first a vehicle).
        keys: Their keys.
        b_is_pose: Whether the second end is a vehicle.
        horizontal_m: The horizontal range.
        stated_m: The range's own stated sigma.
        bias: The link bias's key, if estimated.
        scale: The range scale's key, if estimated.
    """

    ends: tuple[str, str]
    keys: tuple[int, int]
    b_is_pose: bool
    horizontal_m: float
    stated_m: float
    bias: int | None
    scale: int | None

    def factor(self, cfg: GraphConfig) -> Any:
        """The factor under a config (its link's sigma and the robust kernel)."""
        noise = range_noise(cfg.range_sigma(self.ends, self.stated_m), cfg.robust)
        return range_factor(noise, *self.keys, self.b_is_pose, self.horizontal_m, self.bias, self.scale)

    def unknown(self, cfg: GraphConfig, index: int) -> UnknownRange | None:
        """The range as the batch solver folds it, if its factor is custom (at graph position ``index``)."""
        if not needs_custom(self.b_is_pose, self.bias, self.scale):
            return None
        sigma = cfg.range_sigma(self.ends, self.stated_m)
        return UnknownRange(index, self.keys, self.b_is_pose, self.horizontal_m, sigma, cfg.robust, self.bias,
                            self.scale)  # fmt: skip


Term = OdometryTerm | RangeTerm | Any  # anything else: the factor itself, kept as it is


def remade(terms: list[Term], cfg: GraphConfig) -> gtsam.NonlinearFactorGraph:
    """Every factor made again under ``cfg``, in the terms' order."""
    graph = gtsam.NonlinearFactorGraph()
    for term in terms:
        graph.add(term.factor(cfg) if isinstance(term, OdometryTerm | RangeTerm) else term)
    return graph


def unknowns(terms: list[Term], cfg: GraphConfig) -> list[UnknownRange]:
    """The ranges :func:`remade`'s graph holds as custom factors, as the batch solver folds them."""
    out = []
    for i, term in enumerate(terms):
        u = term.unknown(cfg, i) if isinstance(term, RangeTerm) else None
        if u is not None:
            out.append(u)
    return out

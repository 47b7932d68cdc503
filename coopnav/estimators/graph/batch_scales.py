"""A batch graph's odometry scales found at its end: one joint solve with each vehicle's scale an unknown.

The incremental modes carry each vehicle's odometry scale error as an unknown
from its first node (:mod:`~coopnav.estimators.graph.scaled_odometry`); the pair
batch calibrates it in an outer loop (:mod:`~coopnav.estimators.graph.calibrate`).
A view whose batch does not calibrate (the fleet) would otherwise solve another
problem than its incremental modes, with every scale held at ``odometry_scale``.
Carrying the scales through the build costs Python factor calls at every
checkpoint solve (a 1 h, 8-vehicle log: 322 s against 22 s held), so the batch
is built and solved with built-in factors at the held scales, and then
:func:`joint_scales` makes every odometry term the scaled factor of its
vehicle's scale unknown (the drift prior's ``scale_error_sigma`` about the
stated value, as in the incremental modes): the incremental modes' graph
exactly. Its minimum is found from the held one by
:func:`~coopnav.estimators.graph.polish.polish` with the held-scale proxy
(Levenberg-Marquardt on the proxy in C++, then Gauss-Newton steps on the graph),
and each scale's sigma is its marginal there. The batch then takes the scales as its own (as a calibration's are taken,
:meth:`~coopnav.estimators.graph.core.PoseGraph.renoise`), so its poses are the
joint minimum's and its covariances are conditional on the scales.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import gtsam
import numpy as np

from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.folds import folded_ranges
from coopnav.estimators.graph.keys import odometry_scale_key
from coopnav.estimators.graph.polish import polish
from coopnav.estimators.graph.scaled_odometry import held_scales, scaled_odometry_factor
from coopnav.estimators.graph.terms import OdometryTerm, Term, remade, unknowns


@dataclass(frozen=True, slots=True)
class JointScales:
    """The joint minimum with the scales free.

    Attributes:
        poses: Every variable but the scales at the joint minimum (the batch's new start).
        scales: Vehicle -> ``(s, one-sigma)``: its DR distance reads ``(1 + s)`` times the true one.
    """

    poses: gtsam.Values
    scales: Mapping[str, tuple[float, float]]


def joint_scales(
    terms: list[Term], stated: GraphConfig, values: gtsam.Values, chains: Mapping[str, str],
    start: Mapping[str, float],
) -> JointScales:  # fmt: skip
    """The minimum of the batch graph with each named vehicle's odometry scale an unknown (module docstring).

    Args:
        terms: The batch graph's terms (:attr:`~coopnav.estimators.graph.core.PoseGraph.terms`).
        stated: The settings as given: the scales' priors are about its ``odometry_scale``.
        values: The batch's solution at the scales ``start``.
        chains: Vehicle -> its chain's label, for the vehicles whose scale is freed.
        start: Each freed vehicle's scale error the graph holds now (the solve's start).

    Returns:
        The joint minimum.
    """
    keys = {v: odometry_scale_key(label) for v, label in chains.items()}
    graph = gtsam.NonlinearFactorGraph()
    scaled: dict[tuple[int, int], OdometryTerm] = {}
    rest: list[Term] = []
    for term in terms:
        if isinstance(term, OdometryTerm) and term.vehicle in keys:
            scaled[term.keys] = term
            graph.add(scaled_odometry_factor(term.noise(stated), term.keys, keys[term.vehicle], term.increment))
        else:
            rest.append(term)
    offset = graph.size()  # the rest follow the scaled odometry factors
    graph.push_back(remade(rest, stated))
    initial = gtsam.Values(values)
    noise = gtsam.noiseModel.Isotropic.Sigma(1, stated.prior.scale_error_sigma)
    for vehicle, key in keys.items():
        graph.add(gtsam.PriorFactorDouble(key, stated.scale_of(vehicle), noise))
        initial.insert(key, start[vehicle])

    # Levenberg-Marquardt on the held-scale proxy (built-in factors only: C++), then the joint steps.
    # Range bias or scale unknowns are custom factors too: the proxy folds them at the start's values.
    folds = [replace(u, index=u.index + offset) for u in unknowns(rest, stated)]
    joint = polish(graph, initial, lambda g, v: folded_ranges(held_scales(g, v, stated, keys, scaled), v, folds))
    # The scales' joint marginal, by QR on the whitened Jacobian (the batch's own rule, for its conditioning),
    # with the scales eliminated last: their marginal is then the root clique's own conditional alone,
    # where one taken across cliques inverts their shortcuts (indeterminate on a short, straight log).
    linear = graph.linearize(joint)
    last = gtsam.Ordering.ColamdConstrainedLastGaussianFactorGraph(linear, gtsam.KeyVector(list(keys.values())))
    bayes = linear.eliminateMultifrontal(last, gtsam.EliminateQR)
    cov = np.asarray(bayes.jointMarginalCovariance(list(keys.values())).fullMatrix())
    poses = gtsam.Values(joint)
    for key in keys.values():
        poses.erase(key)
    sigmas = dict(zip(keys, np.sqrt(np.diag(cov)), strict=True))
    return JointScales(poses, {v: (joint.atDouble(k), float(sigmas[v])) for v, k in keys.items()})

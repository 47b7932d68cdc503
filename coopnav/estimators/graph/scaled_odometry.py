"""A vehicle's odometry scale error as an unknown of the graph: the incremental modes' own calibration.

A vehicle whose DR distance reads ``(1 + s)`` times the true one has true
increments ``c = 1 / (1 + s)`` times its DR ones (the heading increment is
unchanged). The batch graph finds ``s`` by calibration (:mod:`.calibrate.scale`,
an outer loop that remakes its factors); an incremental solver cannot remake
the factors it has folded in, so there ``s`` is a ``double`` variable per
vehicle, with the drift prior's ``scale_error_sigma`` about the configured value,
and each odometry factor is :func:`scaled_odometry_factor`: the
``BetweenFactorPose2`` of ``c`` times the DR translation. The ranges see the
vehicles' relative drift, so ``s`` is found the way a compass bias is: from the
ring of ranges bending away from the DR track.

GTSAM has no built-in factor of two ``Pose2`` and a ``double`` of this form, so
this is a Python ``CustomFactor``; its pose Jacobians are the built-in
``BetweenFactorPose2``'s own (linearised with a unit noise), and its scale
Jacobian is exact (:func:`scale_direction`). Only the
incremental modes use it, where iSAM2 relinearises a few factors per update.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import gtsam
import numpy as np

from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.terms import OdometryTerm
from coopnav.frames import FloatArray

_UNIT = gtsam.noiseModel.Unit.Create(3)


def _between(keys: tuple[int, int], increment: tuple[float, float, float], c: float) -> Any:
    x, y, theta = increment
    return gtsam.BetweenFactorPose2(keys[0], keys[1], gtsam.Pose2(c * x, c * y, theta), _UNIT)


def scale_direction(increment: tuple[float, float, float]) -> tuple[float, float]:
    """How the error's ``m(c)^-1 h`` moves per unit of ``c``: ``-R(-theta) (x, y)``.

    ``m(c) = (c x, c y, theta)``, so ``m(c)^-1 h`` has translation
    ``R(-theta) (h_t - c (x, y))`` and heading ``h_theta - theta``: only its translation
    moves with ``c``, by this vector.
    """
    x, y, theta = increment
    ct, st = math.cos(theta), math.sin(theta)
    return -(ct * x + st * y), -(-st * x + ct * y)


def scaled_odometry_factor(
    noise: Any, keys: tuple[int, int], scale_key: int, increment: tuple[float, float, float]
) -> Any:
    """The odometry factor of one DR increment with the vehicle's scale error ``s`` an unknown.

    Args:
        noise: The increment's (along, across, heading) noise model.
        keys: The two nodes.
        scale_key: The vehicle's ``s`` (a ``double``).
        increment: The DR increment ``(x, y, theta)`` in the first node's frame, unscaled.

    Returns:
        A ``CustomFactor`` on ``(keys[0], keys[1], scale_key)``.
    """
    u_x, u_y = scale_direction(increment)

    def error(_: Any, values: Any, jacobians: Any) -> FloatArray:
        c = 1.0 / (1.0 + values.atDouble(scale_key))
        between = _between(keys, increment, c)
        err = np.asarray(between.unwhitenedError(values), dtype=np.float64)
        if jacobians is not None:
            a, _ = between.linearize(values).jacobian()  # unit noise: the unwhitened Jacobian
            jacobians[0] = np.ascontiguousarray(a[:, :3])
            jacobians[1] = np.ascontiguousarray(a[:, 3:6])
            # Logmap is linear in the translation at a fixed heading (err[2], which c leaves
            # alone), so its derivative along c is Logmap of the moving direction at that heading.
            along = gtsam.Pose2.Logmap(gtsam.Pose2(u_x, u_y, err[2]))
            # dc/ds = -1 / (1 + s)^2 = -c^2.
            jacobians[2] = np.array([[-c * c * along[0]], [-c * c * along[1]], [0.0]])
        return err

    return gtsam.CustomFactor(noise, gtsam.KeyVector([keys[0], keys[1], scale_key]), error)


def held_scales(
    graph: gtsam.NonlinearFactorGraph,
    values: gtsam.Values,
    config: GraphConfig,
    scales: Mapping[str, int],
    scaled: Mapping[tuple[int, int], OdometryTerm],
) -> gtsam.NonlinearFactorGraph:
    """``graph`` with each scaled odometry factor made built-in at the scale ``values`` hold.

    This is :func:`~coopnav.estimators.graph.polish.polish`'s proxy: its Levenberg-Marquardt
    stage then runs in C++ only, and its Gauss-Newton steps on ``graph`` free the scales again.

    Args:
        graph: The factors (some of them :func:`scaled_odometry_factor`).
        values: Values holding the scale unknowns.
        config: The graph's settings (their odometry scales are replaced by the held ones).
        scales: Each vehicle's scale unknown's key.
        scaled: Each scaled odometry factor's term, by its two nodes' keys.

    Returns:
        The proxy graph: every other factor unchanged.
    """
    held = {v: replace(config, odometry_scale={**config.odometry_scale, v: values.atDouble(k)})
            for v, k in scales.items() if values.exists(k)}  # fmt: skip
    out = gtsam.NonlinearFactorGraph()
    for i in range(graph.size()):
        f = graph.at(i)
        if f is None:
            continue
        keys = tuple(f.keys())
        # Only scaled odometry factors are in ``scaled`` (a 3-key range factor joins two vehicles: never there).
        term = scaled.get((keys[0], keys[1])) if isinstance(f, gtsam.CustomFactor) and len(keys) == 3 else None
        out.add(f if term is None or term.vehicle not in held else term.factor(held[term.vehicle]))
    return out

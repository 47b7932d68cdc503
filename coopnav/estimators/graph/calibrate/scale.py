"""The odometry scale step: each vehicle's DR multiplier, jointly with the poses.

A vehicle's factors hold its DR increments times ``c = 1 / (1 + s)``. The
weighted least-squares fit of the solved increments (along and across track)
against the DR ones gives the alternating update ``dc = u^T b / u^T u``, with ``u``
the whitened DR translations. Holding the poses fixed, that step is too short by
how much of ``u`` the poses absorb, so it is taken through the hat matrix:
``dc = u^T (I - H) b / u^T (I - H) u``, the joint Gauss-Newton step of poses and
``c``; ``1 / u^T (I - H) u`` is ``c``'s variance. Every vehicle's ``c`` is stepped
jointly (:func:`scale_steps`): ranges see the vehicles' relative drift, so their
scales are strongly correlated.
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from coopnav.estimators.graph.calibrate.redundancy import Components, names
from coopnav.estimators.graph.core import PoseGraph
from coopnav.frames import FloatArray

#: The step of the central difference in the odometry multiplier c (near 1): about the cube
#: root of the float epsilon, where truncation and rounding errors balance.
_DC = 1e-5
#: A multiplier's sigma at which the log says nothing about it (``c`` could as well be 0 or 2).
_UNSEEN_SIGMA = 1.0


def scale_steps(core: PoseGraph, values: gtsam.Values, comps: Components) -> dict[str, tuple[float, float, float]]:
    """Per vehicle the joint Gauss-Newton step of its odometry multiplier ``c`` and ``c``'s sigma.

    With ``U`` the vehicles' columns, ``dc = (U^T (I - H) U)^-1 U^T (I - H) b``, whose
    inverse is the multipliers' covariance (module docstring).

    Args:
        core: The solved graph's core.
        values: Its solution.
        comps: The components at that solution.

    Returns:
        Vehicle -> ``(dc, sigma_c, the whole step's length in standard errors)``, for the
        vehicles whose scale the log sees (``sigma_c`` below 1; the others keep theirs).
    """
    graph = core.factors()
    poses, _ = names(core)
    starts = np.concatenate([[0], np.cumsum([graph.at(i).dim() for i in range(graph.size())])]).astype(int)
    columns: dict[str, FloatArray] = {}
    for i in range(graph.size()):
        f = graph.at(i)
        if not isinstance(f, gtsam.BetweenFactorPose2):
            continue
        vehicle = poses[f.keys()[0]][0]
        c = 1.0 / (1.0 + core.config.scale_of(vehicle))
        m = f.measured()
        u = columns.setdefault(vehicle, np.zeros(comps.residuals.size))
        # The whitened error's derivative in c, by central differences: the measured
        # increment is c times the DR one, and its error lives in the measured end's frame.
        e = [
            gtsam.BetweenFactorPose2(f.keys()[0], f.keys()[1], gtsam.Pose2(m.x() * k, m.y() * k, m.theta()),
                                     f.noiseModel()).whitenedError(values)
            for k in (1.0 + _DC / c, 1.0 - _DC / c)
        ]  # fmt: skip
        u[starts[i] : starts[i] + 3] = (e[0] - e[1]) / (2.0 * _DC)
    a, b = comps.jacobian, comps.residuals
    kept = list(columns)
    while kept:
        u = np.stack([columns[v] for v in kept], axis=1)
        projected = u - a @ comps.solve(np.asarray(a.T @ u))  # (I - H) U
        info = u.T @ projected
        diag = np.diag(info)
        if float(np.min(np.linalg.eigvalsh(info))) <= 0.0:
            kept.pop(int(np.argmin(diag)))  # a scale the log cannot see at all (a few ranges)
            continue
        cov = np.linalg.inv(info)
        sigmas = np.sqrt(np.diag(cov))
        # A multiplier known no better than +-1 (c near 1) could be 0 or 2: the log does not see it.
        weak = [v for v, sd in zip(kept, sigmas, strict=True) if not sd < _UNSEEN_SIGMA]
        if not weak:
            dc = cov @ (projected.T @ b)
            # The step's length in its own standard errors (Mahalanobis): the convergence test.
            length = math.sqrt(max(float(dc @ info @ dc), 0.0))
            return {v: (float(dc[i]), float(sigmas[i]), length) for i, v in enumerate(kept)}
        kept = [v for v in kept if v not in weak]
    return {}

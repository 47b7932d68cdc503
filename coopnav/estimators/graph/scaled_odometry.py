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
this is a Python ``CustomFactor``: the built-in ``BetweenFactorPose2``'s error and
pose Jacobians written out in floats (GTSAM's ``Logmap`` and ``LogmapDerivative``),
and an exact scale Jacobian (:func:`scale_direction`). Only the incremental modes
use it, where iSAM2 relinearises a few factors per update, and a window's worth
when the scale or a whole chain moves past its threshold.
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

#: Below this heading (rad) GTSAM's ``Pose2.Logmap`` returns the translation as it is (its own cut).
_LOG_SMALL_RAD = 1e-10
#: Below this heading (rad) GTSAM's ``Pose2.LogmapDerivative`` takes its first-order form (its own cut).
_LOG_DERIVATIVE_SMALL_RAD = 1e-5


def scale_direction(increment: tuple[float, float, float]) -> tuple[float, float]:
    """How the error's ``m(c)^-1 h`` moves per unit of ``c``: ``-R(-theta) (x, y)``.

    ``m(c) = (c x, c y, theta)``, so ``m(c)^-1 h`` has translation
    ``R(-theta) (h_t - c (x, y))`` and heading ``h_theta - theta``: only its translation
    moves with ``c``, by this vector.
    """
    x, y, theta = increment
    ct, st = math.cos(theta), math.sin(theta)
    return -(ct * x + st * y), -(-st * x + ct * y)


def _wrapped(angle: float) -> float:
    """An angle in ``(-pi, pi]``, as a ``Rot2``'s ``theta()`` reads it."""
    return math.atan2(math.sin(angle), math.cos(angle))


def _log_translation(tx: float, ty: float, w: float, cw: float, sw: float) -> tuple[float, float]:
    """The translation part of ``Pose2.Logmap`` of the pose ``(tx, ty, w)``, ``cw, sw`` its cosine and sine.

    GTSAM's formula in its order of operations (so the two round alike where ``w`` is tiny and
    ``R(w)^T t - t`` cancels): ``w / det * R(pi/2) (R(w)^T t - t)``, ``det = (cw - 1)^2 + sw^2``;
    the translation itself below GTSAM's own cut.
    """
    if abs(w) < _LOG_SMALL_RAD:
        return tx, ty
    c1 = cw - 1.0
    k = w / (c1 * c1 + sw * sw)
    a, b = (cw * tx + sw * ty) - tx, (-sw * tx + cw * ty) - ty
    return k * -b, k * a


def _log_derivative(v: tuple[float, float, float]) -> tuple[tuple[float, float, float], ...]:
    """``Pose2.LogmapDerivative`` at the tangent vector ``v`` (GTSAM's closed form), row by row."""
    v1, v2, alpha = v
    if abs(alpha) <= _LOG_DERIVATIVE_SMALL_RAD:
        return (1.0, 0.0, 0.5 * v2), (0.0, 1.0, -0.5 * v1), (0.0, 0.0, 1.0)
    half_cot = 0.5 * math.sin(alpha) / (1.0 - math.cos(alpha))
    inv = 1.0 / alpha
    return (
        (alpha * half_cot, -0.5 * alpha, v1 * inv - v1 * half_cot + 0.5 * v2),
        (0.5 * alpha, alpha * half_cot, v2 * inv - v2 * half_cot - 0.5 * v1),
        (0.0, 0.0, 1.0),
    )


def scaled_odometry_factor(
    noise: Any, keys: tuple[int, int], scale_key: int, increment: tuple[float, float, float]
) -> Any:
    """The odometry factor of one DR increment with the vehicle's scale error ``s`` an unknown.

    Its error is the built-in ``BetweenFactorPose2``'s of the measurement ``m(c) = (c x, c y, theta)``,
    ``c = 1 / (1 + s)``: ``e = Logmap(m^-1 p1^-1 p2)``, with that factor's pose Jacobians
    ``-J Ad((p1^-1 p2)^-1)`` and ``J`` (``J = LogmapDerivative(e)``). Written out in floats
    rather than by making that factor at every call: iSAM2 calls this once per relinearised
    factor, and the Python calls of a window's worth were most of a spiking update's time
    (a call 24 us that way, a third of it now).

    Args:
        noise: The increment's (along, across, heading) noise model.
        keys: The two nodes.
        scale_key: The vehicle's ``s`` (a ``double``).
        increment: The DR increment ``(x, y, theta)`` in the first node's frame, unscaled.

    Returns:
        A ``CustomFactor`` on ``(keys[0], keys[1], scale_key)``.
    """
    x, y, theta = increment
    u_x, u_y = scale_direction(increment)
    cm, sm = math.cos(theta), math.sin(theta)
    k1, k2 = keys

    def error(_: Any, values: Any, jacobians: Any) -> FloatArray:
        c = 1.0 / (1.0 + values.atDouble(scale_key))
        p1, p2 = values.atPose2(k1), values.atPose2(k2)
        t1 = p1.theta()
        c1, s1 = math.cos(t1), math.sin(t1)
        dx, dy = p2.x() - p1.x(), p2.y() - p1.y()
        # h = p1^-1 p2, then d = m(c)^-1 h; only d's heading is wrapped (as a Rot2 reads it):
        # h's enters through its sine and cosine alone.
        h_x, h_y, h_t = c1 * dx + s1 * dy, -s1 * dx + c1 * dy, p2.theta() - t1
        ex, ey = h_x - c * x, h_y - c * y
        d_x, d_y, w = cm * ex + sm * ey, -sm * ex + cm * ey, _wrapped(h_t - theta)
        cw, sw = math.cos(w), math.sin(w)
        v_x, v_y = _log_translation(d_x, d_y, w, cw, sw)
        if jacobians is not None:
            (j11, j12, j13), (j21, j22, j23), _ = j = _log_derivative((v_x, v_y, w))
            # Ad(h^-1) = [[ch, sh, i_y], [-sh, ch, -i_x], [0, 0, 1]], h^-1's translation (i_x, i_y).
            ch, sh = math.cos(h_t), math.sin(h_t)
            i_x, i_y = -(ch * h_x + sh * h_y), sh * h_x - ch * h_y
            jacobians[0] = np.array(
                [
                    [sh * j12 - ch * j11, -(sh * j11 + ch * j12), j12 * i_x - j11 * i_y - j13],
                    [sh * j22 - ch * j21, -(sh * j21 + ch * j22), j22 * i_x - j21 * i_y - j23],
                    [0.0, 0.0, -1.0],
                ]
            )
            jacobians[1] = np.array(j)
            # Logmap is linear in the translation at a fixed heading (w, which c leaves alone),
            # so its derivative along c is Logmap of the moving direction at that; dc/ds = -c^2.
            a_x, a_y = _log_translation(u_x, u_y, w, cw, sw)
            jacobians[2] = np.array([[-c * c * a_x], [-c * c * a_y], [0.0]])
        return np.array([v_x, v_y, w])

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

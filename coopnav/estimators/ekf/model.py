"""What the EKF's state means: the correction map, the process noise and the range function.

Pure functions of the settings and the DR tracks received: ``c(t) = G(t) x``
(:func:`correction_map`), the process noise between two times
(:func:`process_noise`), and for one range ``h(x)`` with its Jacobian
(:func:`measurement_model`), predicted with the shared
:func:`~coopnav.models.slant_range` and :func:`~coopnav.models.drift.range_from_theta`.
"""

from __future__ import annotations

import math

import numpy as np

from coopnav.estimators.ekf.config import EkfConfig, HxFunction
from coopnav.estimators.inputs import RangeObs, RelativeInputs
from coopnav.estimators.track import DrTrack
from coopnav.frames import FloatArray
from coopnav.models import slant_range
from coopnav.models.drift import gauge_direction, offset_drift_matrix, range_from_theta

_PERCENT = 100.0
#: Relinearisations of one range's iterated update, and the halvings of a step that raises its cost.
_IEKF_STEPS = 8
_IEKF_HALVINGS = 12


def _displacement(track: DrTrack, t: float) -> tuple[float, float]:
    """A track's DR displacement from its origin at ``t`` (zero for an empty track: no DR yet)."""
    if not len(track):
        return (0.0, 0.0)
    p, o = track.at(t), track.origin
    return (p.north - o.north, p.east - o.east)


def start_time(inputs: RelativeInputs) -> float:
    """When the prior applies: the earliest DR origin (0 before any DR)."""
    origins = [tr.origin.t for tr in (inputs.fv, inputs.lv) if len(tr)]
    return min(origins) if origins else 0.0


def correction_map(config: EkfConfig, inputs: RelativeInputs, t: float) -> FloatArray:
    """``G(t)`` with ``c(t) = G(t) x``: the identity, or ``[I, M(t)]``."""
    if config.model == "offset":
        return np.eye(2)
    if len(inputs.lv) and len(inputs.fv):
        lv, fv = inputs.displacements(t)
    else:
        lv, fv = _displacement(inputs.lv, t), _displacement(inputs.fv, t)
    return offset_drift_matrix(lv, fv)


def process_noise(config: EkfConfig, inputs: RelativeInputs, t0: float, t1: float) -> FloatArray:
    """The state's process noise accumulated between two times (zero if ``t1 <= t0``).

    Drift model: ``theta`` walks by ``d theta`` and ``o`` by ``-M(t0) d theta``, so the
    correction at ``t0`` is unchanged and only the displacement after it is turned.
    """
    if config.model == "offset":
        distance = sum(tr.distance_between(t0, t1) for tr in (inputs.fv, inputs.lv) if len(tr))
        return np.eye(2) * (config.offset_rate_percent_dt / _PERCENT * distance) ** 2
    b = np.vstack([-correction_map(config, inputs, t0)[:, 2:], np.eye(4)]) * config.theta_walk
    return np.asarray(b @ b.T) * max(t1 - t0, 0.0)


def unit_gauge(config: EkfConfig, inputs: RelativeInputs, x: FloatArray) -> FloatArray | None:
    """The drift model's unit direction at ``x`` that no range sees (:func:`~coopnav.models.drift.gauge_direction`).

    ``None`` for the offset model, whose two unknowns the ranges see.
    """
    if config.model != "drift":
        return None
    fo, lo = inputs.fv.origin, inputs.lv.origin
    n = gauge_direction(x, np.array([lo.north, lo.east]), np.array([fo.north, fo.east]))
    return np.asarray(n / float(np.linalg.norm(n)), dtype=np.float64)


def gauge_information(config: EkfConfig, inputs: RelativeInputs, x: FloatArray, t: float) -> float:
    """What the prior knows along the state's unit gauge (:func:`unit_gauge`) at ``t``: ``n^T Y0 n``.

    Taken in the drift's own coordinates, not in the state's linear ``(a, b)``: turning a
    vehicle's track by ``psi`` multiplies its ``1 + a + i b`` by ``e^{i psi}``, so its compass
    bias moves by ``psi`` and its speed scale not at all. The state's prior on ``a`` (a
    0.2 % scale) would instead count a bias ``b`` as ``b^2 / sigma_a^2`` of information along
    the gauge: one 7 deg bias adds 5.1 times the two 3 deg compass priors' (3713 against 730
    per rad^2), which would floor the ring's sigma 2.5 times too tight. Per radian of the common turn the
    prior knows ``1 / sigma_b^2`` of each vehicle's compass bias (widened by its walk since
    the start) and the origin offsets' ``|z|^2 / sigma_o^2`` (``z`` the LV's origin seen from
    the FV's).

    Args:
        config: The settings (the drift model).
        inputs: The DR tracks received (their origins).
        x: The state.
        t: When.

    Returns:
        The information along the unit gauge (0 for the offset model, which has none).
    """
    if config.model != "drift":
        return 0.0
    fo, lo = inputs.fv.origin, inputs.lv.origin
    n = gauge_direction(x, np.array([lo.north, lo.east]), np.array([fo.north, fo.east]))
    elapsed = max(t - start_time(inputs), 0.0)
    sigma_b = np.array(config.prior.theta_sigma)[[1, 3]]
    walk_b = config.theta_walk[[1, 3]]
    per_turn = float(n[:2] @ n[:2]) / config.prior.origin_correction_variance
    per_turn += float(np.sum(1.0 / (sigma_b**2 + walk_b**2 * elapsed)))
    return per_turn / float(n @ n)


def measurement_model(config: EkfConfig, m: FloatArray, obs: RangeObs) -> tuple[HxFunction, HxFunction]:
    """The range function ``h(x)`` (shape ``(1,)``) and its Jacobian (``(1, n)``) for one range.

    Args:
        config: The settings (the model).
        m: ``G`` at the range's time (:func:`correction_map`; unused by the offset model).
        obs: The range with both DR poses at its time.

    Returns:
        ``(hx, jacobian)``.
    """
    d = np.asarray(obs.d, dtype=np.float64)
    dz = obs.dz_m
    if config.model == "offset":

        def hx(x: FloatArray) -> FloatArray:
            return np.atleast_1d(slant_range(d, x, dz).range_m)

        def jacobian(x: FloatArray) -> FloatArray:
            return slant_range(d, x, dz).d_b.reshape(1, -1)

        return hx, jacobian

    def hx_drift(x: FloatArray) -> FloatArray:
        return np.atleast_1d(range_from_theta(x, d, m, dz).range_m)

    def jacobian_drift(x: FloatArray) -> FloatArray:
        return range_from_theta(x, d, m, dz).d_a.reshape(1, -1)

    return hx_drift, jacobian_drift


def iterated_update(
    x0: FloatArray, p0: FloatArray, z: float, r: float, hx: HxFunction, jacobian: HxFunction,
    gauge: FloatArray | None,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """One range's iterated EKF update: Gauss-Newton on the prior-plus-range MAP, each step lowering it.

    A plain EKF update moves the state by ``K y`` along the tangent of the range
    circle; with a covariance long along that circle (a straight run, an early
    start) that lands hundreds of metres off the circle. Relinearising at the
    new state (at most :data:`_IEKF_STEPS` times, halving a step that raises
    ``|x - x0|^2_P + (z - h(x))^2 / r``) keeps the state on it. The covariance is
    the Joseph form at the final linearisation. With a ``gauge`` direction the
    Jacobian is projected off it (the update never moves the state along the
    direction the ranges cannot see).

    Returns:
        The state and its covariance.
    """

    def cost(x: FloatArray) -> float:
        d = x - x0
        return float(d @ np.linalg.solve(p0, d) + (z - float(hx(x)[0])) ** 2 / r)

    def gain(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        h = jacobian(x).reshape(1, -1)
        if gauge is not None:
            h = h - np.outer(h @ gauge, gauge)
        return h, (p0 @ h.T) / (float((h @ p0 @ h.T)[0, 0]) + r)

    x, c = x0.copy(), cost(x0)
    for _ in range(_IEKF_STEPS):
        h, k = gain(x)
        target = x0 + k[:, 0] * (z - float(hx(x)[0]) - float((h @ (x0 - x))[0]))
        step = target - x
        for _halving in range(_IEKF_HALVINGS):
            t_c = cost(x + step)
            if t_c <= c:
                break
            step = step / 2.0
        else:
            break
        x, c = x + step, t_c
        if float(np.max(np.abs(step))) <= 1e-9 * max(1.0, float(np.max(np.abs(x)))):
            break
    h, k = gain(x)
    a = np.eye(x0.size) - k @ h
    return x, np.asarray(a @ p0 @ a.T + r * (k @ k.T), dtype=np.float64)


def gauge_floored(p: FloatArray, gauge: FloatArray, prior_information: float) -> FloatArray:
    """The covariance with no more information along the gauge than the prior's: only the prior decides it.

    Why. A range's Jacobian is orthogonal to the gauge at its own linearisation point, but the
    gauge turns with the state (:func:`~coopnav.models.drift.gauge_direction` depends on ``o`` and
    ``theta``), so ranges linearised at earlier states add information along the current one,
    which no range carries. The error then lies along it (the common turn of both tracks, along
    the range ring) while ``P`` claims metres less there.

    What. Along ``n`` the state's conditional information is ``q = n^T P^-1 n``, the prior's
    ``q0`` (:func:`gauge_information`); when ``q > q0`` the information ``Y = P^-1`` loses the rank-one part
    ``g (Y n)(Y n)^T`` that brings ``q`` down to ``q0``, which by Sherman-Morrison is
    ``P' = P + (1/q0 - 1/q) n n^T``. The covariance only grows, and only along ``n``.

    The filter floors the covariance it reports, not its own ``P``: its state and gains stay
    as they were. Floored inside the filter, ``P' H^T = P H^T`` would hold only for a Jacobian
    orthogonal to ``n``, which the restart-projected ones are not: on the robustness subset
    (``--stride 3``) the turning group's final median went 6.6 -> 18.6 m, and with unprojected
    Jacobians 14.4 m (the earlier attempt, the ranges' information along the gauge taken out of
    ``P`` itself, let sim-correction's shared compass bias drift 5 deg).

    Args:
        p: The state covariance ``(n, n)``.
        gauge: The unit gauge at the state (:func:`unit_gauge`).
        prior_information: The prior's information along it, ``q0`` (:func:`gauge_information`).

    Returns:
        The covariance (``p`` itself when it is within the prior's information along ``gauge``).
    """
    q, q0 = float(gauge @ np.linalg.solve(p, gauge)), prior_information
    if not (math.isfinite(q) and math.isfinite(q0)) or q0 <= 0.0 or q <= q0:
        return p
    return np.asarray(p + (1.0 / q0 - 1.0 / q) * np.outer(gauge, gauge), dtype=np.float64)

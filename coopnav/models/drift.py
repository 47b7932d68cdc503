"""The relative DR drift model: what a compass bias and a speed scale error do.

A vehicle whose compass reads ``beta`` too high and whose speed sensor reads a
fraction ``s`` too high steers its believed track, so its true displacement is
its DR displacement turned by ``-beta`` and shrunk by ``k = 1 / (1 + s)``:
``p_true(t) = p0 + k R(-beta) (p_dr(t) - p0)``. Its DR error is therefore
linear in its DR displacement ``D = p_dr - p0``:

    e(t) = (k R(-beta) - I) D(t) = [[a, -b], [b, a]] D(t) = S(D(t)) (a, b),

with ``a = k cos(beta) - 1``, ``b = -k sin(beta)`` and ``S(D) = [[D_n, -D_e],
[D_e, D_n]]``. The relative correction the FV adds to the LV's report is
``c(t) = e_LV(t) - e_FV(t) = M(t) theta`` with ``theta = (a_L, b_L, a_F, b_F)``
and ``M(t) = [S(D_LV(t)), -S(D_FV(t))]``: linear in four constants, which is
what the EKF's bias state and the Cramer-Rao bound use. (The factor graph
models the same physics with poses and a loose initial heading per vehicle.)

The DR origins need not be truth: ``c(t) = o + M(t) theta`` with ``o`` the
correction at the origins (the unknown initial offset) is still linear, in the
six constants ``x = (o, theta)`` of :func:`offset_drift_matrix`. A rigid rotation
``phi`` of the LV's track about its origin is ``a_L = cos(phi) - 1``,
``b_L = sin(phi)`` exactly, so a global placement of the LV's track
(:mod:`coopnav.estimators.hypotheses`) is a point of this state
(:func:`compose_rigid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav import limits, validate
from coopnav.frames import ArrayLike, FloatArray
from coopnav.models.range import RangePrediction, slant_range


def similarity(displacement: ArrayLike) -> FloatArray:
    """``S(D)``: the 2x2 matrix with ``[[a, -b], [b, a]] D = S(D) (a, b)``.

    Args:
        displacement: DR displacements ``(north, east)``, shape ``S + (2,)``.

    Returns:
        Shape ``S + (2, 2)``.
    """
    d = np.asarray(displacement, dtype=np.float64)
    n, e = d[..., 0], d[..., 1]
    return np.stack([np.stack([n, -e], axis=-1), np.stack([e, n], axis=-1)], axis=-2)


def drift_matrix(lv_displacement: ArrayLike, fv_displacement: ArrayLike) -> FloatArray:
    """``M(t) = [S(D_LV), -S(D_FV)]``, so that ``c(t) = M(t) theta``.

    Args:
        lv_displacement: The LV's DR displacement from its DR origin, ``S + (2,)``.
        fv_displacement: The FV's, same shape.

    Returns:
        Shape ``S + (2, 4)``.
    """
    return np.concatenate([similarity(lv_displacement), -similarity(fv_displacement)], axis=-1)


def offset_drift_matrix(lv_displacement: ArrayLike, fv_displacement: ArrayLike) -> FloatArray:
    """``G(t) = [I, M(t)]``, so that ``c(t) = G(t) x`` for ``x = (o_n, o_e, a_L, b_L, a_F, b_F)``.

    ``o`` is the correction at the DR origins: the unknown initial offset of the
    LV's DR origin relative to the FV's (:attr:`DriftPrior.offset_sigma_m`).

    Args:
        lv_displacement: The LV's DR displacement from its DR origin, ``S + (2,)``.
        fv_displacement: The FV's, same shape.

    Returns:
        Shape ``S + (2, 6)``.
    """
    m = drift_matrix(lv_displacement, fv_displacement)
    eye = np.broadcast_to(np.eye(2), (*m.shape[:-2], 2, 2))
    return np.concatenate([eye, m], axis=-1)


def compose_rigid(
    x: ArrayLike, shift: ArrayLike, rotation: float, pivot: ArrayLike, lv_origin: ArrayLike
) -> FloatArray:
    """The offset-drift state after moving the corrected LV track rigidly: exact, not linearised.

    With the corrected LV position ``q(t) = l(t) + c(t)`` (``c = G x``), the moved
    track is ``pivot + shift + R(rotation) (q(t) - pivot)``. In complex numbers
    (``[[a, -b], [b, a]]`` is multiplication by ``a + ib``) that is again
    ``o' + S(D_LV) theta_L' - S(D_FV) theta_F'`` with ``theta_L' = e^{i phi}(1 + theta_L) - 1``,
    ``theta_F' = e^{i phi} theta_F`` and ``o' = pivot + shift + R (o_LV + o - pivot) - o_LV``.

    Args:
        x: ``(o_n, o_e, a_L, b_L, a_F, b_F)``.
        shift: ``(north, east)`` (m).
        rotation: ``phi`` (rad).
        pivot: The rotation's pivot ``(north, east)``.
        lv_origin: The LV's DR origin ``o_LV``.

    Returns:
        The new state, shape ``(6,)``.
    """
    xs = np.asarray(x, dtype=np.float64)
    turn = complex(math.cos(rotation), math.sin(rotation))
    p = complex(*np.asarray(pivot, dtype=np.float64))
    o_lv = complex(*np.asarray(lv_origin, dtype=np.float64))
    o = p + complex(*np.asarray(shift, dtype=np.float64)) + turn * (o_lv + complex(xs[0], xs[1]) - p) - o_lv
    lv = turn * (1.0 + complex(xs[2], xs[3])) - 1.0
    fv = turn * complex(xs[4], xs[5])
    return np.array([o.real, o.imag, lv.real, lv.imag, fv.real, fv.imag])


def gauge_direction(x: ArrayLike, lv_origin: ArrayLike, fv_origin: ArrayLike) -> FloatArray:
    """The state's one direction the ranges cannot see: both tracks turned together about the FV's origin.

    Ranges are unchanged when both true tracks turn by ``psi`` about the FV's DR
    origin (the frame's gauge); in the state that is ``o' = o_FV + e^{i psi}(o_LV + o
    - o_FV) - o_LV`` and ``theta' = e^{i psi}(1 + theta) - 1`` for both vehicles. Only the
    compass-bias prior decides it. This is its derivative at ``psi = 0``.

    Args:
        x: ``(o_n, o_e, a_L, b_L, a_F, b_F)``.
        lv_origin: The LV's DR origin.
        fv_origin: The FV's DR origin.

    Returns:
        Shape ``(6,)``.
    """
    xs = np.asarray(x, dtype=np.float64)
    z = np.asarray(lv_origin, dtype=np.float64) + xs[:2] - np.asarray(fv_origin, dtype=np.float64)
    return np.array([-z[1], z[0], -xs[3], 1.0 + xs[2], -xs[5], 1.0 + xs[4]])


def turn_gauge(x: ArrayLike, psi: float, lv_origin: ArrayLike, fv_origin: ArrayLike) -> FloatArray:
    """The state with both tracks turned by ``psi`` about the FV's DR origin (:func:`gauge_direction`).

    Args:
        x: ``(o_n, o_e, a_L, b_L, a_F, b_F)``.
        psi: The turn (rad).
        lv_origin: The LV's DR origin.
        fv_origin: The FV's DR origin.

    Returns:
        Shape ``(6,)``.
    """
    xs = np.asarray(x, dtype=np.float64)
    turn = complex(math.cos(psi), math.sin(psi))
    o_lv = complex(*np.asarray(lv_origin, dtype=np.float64))
    o_fv = complex(*np.asarray(fv_origin, dtype=np.float64))
    o = o_fv + turn * (o_lv + complex(xs[0], xs[1]) - o_fv) - o_lv
    lv = turn * (1.0 + complex(xs[2], xs[3])) - 1.0
    fv = turn * (1.0 + complex(xs[4], xs[5])) - 1.0
    return np.array([o.real, o.imag, lv.real, lv.imag, fv.real, fv.imag])


def theta_of(bias_rad: float, scale_error: float) -> tuple[float, float]:
    """A vehicle's ``(a, b)`` from its compass bias and speed scale error.

    Args:
        bias_rad: Compass bias (measured minus true heading), radians.
        scale_error: Speed sensor scale error (measured / true - 1).

    Returns:
        ``(a, b)``.
    """
    k = 1.0 / (1.0 + scale_error)
    return k * math.cos(bias_rad) - 1.0, -k * math.sin(bias_rad)


def range_from_theta(theta: ArrayLike, d: ArrayLike, m: ArrayLike, dz: ArrayLike = 0.0) -> RangePrediction:
    """Predicted slant range ``|d - M theta|`` and its Jacobian with respect to ``theta``.

    Any linear correction model: ``theta`` of :func:`drift_matrix` (4 components) or
    the offset-drift state of :func:`offset_drift_matrix` (6).

    Args:
        theta: Drift parameters, shape ``(n,)`` (or ``S + (n,)``).
        d: FV minus LV DR position at the range time, ``S + (2,)``.
        m: The correction map at the range time, ``S + (2, n)``.
        dz: Depth difference, broadcastable to ``S``.

    Returns:
        A :class:`RangePrediction` whose ``d_a`` is ``d range / d theta`` (``S + (n,)``)
        and ``d_b`` the Jacobian with respect to ``d`` (``S + (2,)``).
    """
    th = np.asarray(theta, dtype=np.float64)
    mm = np.asarray(m, dtype=np.float64)
    c = np.einsum("...ij,...j->...i", mm, th)
    pred = slant_range(d, c, dz)
    d_theta = np.einsum("...i,...ij->...j", pred.d_b, mm)
    return RangePrediction(pred.range_m, d_theta, pred.d_a)


@dataclass(frozen=True, slots=True)
class DriftPrior:
    """What is known of each vehicle's DR error before any range: the drift model's prior.

    Attributes:
        compass_bias_sigma_deg: One-sigma compass bias of each vehicle.
        scale_error_sigma: One-sigma speed scale error of each vehicle.
        origin_sigma_m: One-sigma of the gauge vehicle's DR origin position (m): the FV's,
            whose DR frame the correction is expressed in.
        offset_sigma_m: One-sigma (m, each axis) of every other vehicle's DR origin relative
            to the gauge's: the unknown initial offset. Vehicles that dive or are
            deployed apart start with DR origins tens of metres off; 100 m covers a
            dive start. Set it near ``origin_sigma_m`` only when the starts are surveyed.
    """

    compass_bias_sigma_deg: float = 3.0
    scale_error_sigma: float = 0.002
    origin_sigma_m: float = 1.0
    offset_sigma_m: float = 100.0

    def __post_init__(self) -> None:
        validate.in_range("compass_bias_sigma_deg", self.compass_bias_sigma_deg, 1e-6, 180.0, "deg")
        validate.in_range("scale_error_sigma", self.scale_error_sigma, 1e-9, 0.5)
        validate.positive("origin_sigma_m", self.origin_sigma_m, "m", limits.DISTANCE_M)
        validate.positive("offset_sigma_m", self.offset_sigma_m, "m", limits.DISTANCE_M)

    @property
    def heading_offset_sigma(self) -> float:
        """One-sigma of one vehicle's DR heading relative to another's (rad): two compass biases."""
        return math.sqrt(2.0) * math.radians(self.compass_bias_sigma_deg)

    @property
    def origin_correction_variance(self) -> float:
        """Variance (m^2, each axis) of the correction at the DR origins, ``e_LV(0) - e_FV(0)``.

        The gauge's origin error (``origin_sigma_m``) and the other vehicle's, which is
        that plus the unknown offset (:meth:`offset_origin_sigmas`): ``2 origin^2 + offset^2``.
        """
        return 2.0 * self.origin_sigma_m**2 + self.offset_sigma_m**2

    def offset_origin_sigmas(self) -> tuple[float, float, float]:
        """``(north, east, heading)`` one-sigmas of a non-gauge vehicle's DR origin (m, m, rad)."""
        s = math.hypot(self.origin_sigma_m, self.offset_sigma_m)
        return (s, s, math.radians(self.compass_bias_sigma_deg))

    def origin_sigmas(self) -> tuple[float, float, float]:
        """``(north, east, heading)`` one-sigmas of each vehicle's DR origin (m, m, rad)."""
        s = self.origin_sigma_m
        return (s, s, math.radians(self.compass_bias_sigma_deg))

    @property
    def theta_sigma(self) -> tuple[float, float, float, float]:
        """One-sigma of ``(a_L, b_L, a_F, b_F)`` (small-angle: ``a`` from the scale, ``b`` from the bias)."""
        b = math.radians(self.compass_bias_sigma_deg)
        a = self.scale_error_sigma
        return (a, b, a, b)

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav import validate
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

    Args:
        theta: Drift parameters, shape ``(4,)`` (or ``S + (4,)``).
        d: FV minus LV DR position at the range time, ``S + (2,)``.
        m: The drift matrix at the range time, ``S + (2, 4)``.
        dz: Depth difference, broadcastable to ``S``.

    Returns:
        A :class:`RangePrediction` whose ``d_a`` is ``d range / d theta`` (``S + (4,)``)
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
        validate.positive("origin_sigma_m", self.origin_sigma_m, "m")
        validate.positive("offset_sigma_m", self.offset_sigma_m, "m")

    @property
    def heading_offset_sigma(self) -> float:
        """One-sigma of one vehicle's DR heading relative to another's (rad): two compass biases."""
        return math.sqrt(2.0) * math.radians(self.compass_bias_sigma_deg)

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

"""The graph's factors: DR poses as ``Pose2``, odometry and range noise, and range factors.

GTSAM's built-in (C++) factors are used wherever one fits; only a range with a
scale unknown, or a bias between two vehicles, needs the Python
``CustomFactor`` (about 100 times slower), built on the shared pure range
model :func:`coopnav.models.range.range_residual`. The batch solver never
iterates on it: it folds those ranges into built-in factors
(:mod:`coopnav.estimators.graph.profile`) and linearises the custom factor only
for covariances and calibration.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import gtsam
import numpy as np

from coopnav.estimators.parts import OdometryNoise, RobustKernel
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray
from coopnav.models.range import range_residual

_SECONDS_PER_HOUR = 3600.0
#: Odometry sigmas never go below a millimetre / a thousandth of a degree, so a
#: zero-length increment keeps a well-conditioned (not infinite) information.
MIN_SIGMA_M = 1e-3
MIN_SIGMA_RAD = math.radians(1e-3)
#: Range noise models kept for sharing: one per link's sigma in a graph, with room for a
#: calibration's trial sigmas (beyond it the least recently used is made again when asked).
_SHARED_RANGE_NOISES = 64
_KERNELS: dict[str, Any] = {
    "huber": gtsam.noiseModel.mEstimator.Huber,
    "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
    "tukey": gtsam.noiseModel.mEstimator.Tukey,
}


def pose_of(p: DrPose) -> gtsam.Pose2:
    """A DR pose as a GTSAM ``Pose2`` (``x = north, y = east, theta = heading``: NED's handedness)."""
    return gtsam.Pose2(p.north, p.east, p.heading)


@functools.lru_cache(maxsize=_SHARED_RANGE_NOISES)
def range_noise(sigma: float, robust: RobustKernel) -> Any:
    """The range factor's noise model, robust if asked (the kernel acts on the whitened error).

    One model per ``(sigma, robust)``, shared by every factor that takes it (GTSAM's noise
    models are immutable): made anew, it was half of each range factor's making.

    Args:
        sigma: One-sigma range noise (m).
        robust: The kernel.

    Returns:
        A GTSAM noise model.
    """
    base = gtsam.noiseModel.Isotropic.Sigma(1, sigma)
    if robust.kind == "none":
        return base
    return gtsam.noiseModel.Robust.Create(_KERNELS[robust.kind].Create(robust.k), base)


def odometry_sigmas(odometry: OdometryNoise, distance_m: float, dt_s: float, extra_m: float = 0.0) -> FloatArray:
    """The (along, across, heading) sigmas of a DR increment over a distance and a time.

    Args:
        odometry: The DR-noise settings.
        distance_m: The DR distance travelled.
        dt_s: The time it took.
        extra_m: Position sigma added in quadrature (m), for tracks not from full DR.

    Returns:
        The three sigmas (m, m, rad), each at least its floor.
    """
    walk = math.radians(odometry.heading_walk_deg_per_sqrt_h) * math.sqrt(max(dt_s, 0.0) / _SECONDS_PER_HOUR)
    return np.array([
        max(MIN_SIGMA_M, math.hypot(odometry.along_sigma_frac * distance_m, extra_m)),
        max(MIN_SIGMA_M, math.hypot(odometry.cross_sigma_frac * distance_m, extra_m)),
        max(MIN_SIGMA_RAD, walk),
    ])  # fmt: skip


def odometry_noise(odometry: OdometryNoise, track: DrTrack, t0: float, t1: float, extra_m: float = 0.0) -> Any:
    """The noise of a DR increment between two times: grows with distance and, for heading, time.

    Args:
        odometry: The DR-noise settings.
        track: The vehicle's DR track.
        t0: The earlier time.
        t1: The later time.
        extra_m: Position sigma added in quadrature (m), for tracks not from full DR.

    Returns:
        A diagonal GTSAM noise model (along, across, heading) in the body frame
        (:func:`odometry_sigmas`).
    """
    sigmas = odometry_sigmas(odometry, track.distance_between(t0, t1), t1 - t0, extra_m)
    return gtsam.noiseModel.Diagonal.Sigmas(sigmas)


def link_name(a: str, b: str) -> str:
    """The name of the link between two nodes, whichever ranged to whichever."""
    first, second = sorted((a, b))
    return f"{first}~{second}"


def range_factor(
    noise: Any, pose_a: int, b: int, b_is_pose: bool, measured_m: float, bias: int | None, scale: int | None
) -> Any:
    """The factor of one range: built-in where one fits, else :func:`custom_range_factor`.

    Args:
        noise: The range noise model.
        pose_a: Key of the ranging vehicle's ``Pose2``.
        b: Key of the other end (a ``Pose2`` if ``b_is_pose``, else a beacon's ``Point2``).
        b_is_pose: Whether ``b`` is a vehicle.
        measured_m: The horizontal range.
        bias: Key of the link's bias (a ``double``), if estimated.
        scale: Key of the common scale error (a ``double``), if estimated.

    Returns:
        The factor.
    """
    if not needs_custom(b_is_pose, bias, scale):
        if bias is not None:
            return gtsam.RangeFactorWithTransformBias2D(pose_a, b, bias, measured_m, noise, gtsam.Pose2())
        built_in = gtsam.RangeFactorPose2 if b_is_pose else gtsam.RangeFactor2D
        return built_in(pose_a, b, measured_m, noise)
    return custom_range_factor(noise, pose_a, b, b_is_pose, measured_m, bias, scale)


def needs_custom(b_is_pose: bool, bias: int | None, scale: int | None) -> bool:
    """Whether a range's unknowns need :func:`custom_range_factor` (a scale, or a bias between two poses).

    The batch solver folds such ranges into built-in factors instead
    (:mod:`coopnav.estimators.graph.profile`); the incremental solvers keep the custom factor.
    """
    return scale is not None or (bias is not None and b_is_pose)


def _rotation(theta: float) -> FloatArray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def custom_range_factor(
    noise: Any, pose_a: int, b: int, b_is_pose: bool, measured_m: float, bias: int | None, scale: int | None
) -> Any:
    """A range factor with a bias and/or scale unknown no built-in GTSAM factor covers.

    GTSAM's ``RangeFactorWithTransformBias2D`` covers a bias between a ``Pose2`` and
    a ``Point2``; a pose-to-pose bias or any scale needs this Python
    ``CustomFactor`` (about 100 times slower: used only then).

    Args:
        noise: The range noise model.
        pose_a: Key of the ranging vehicle's ``Pose2``.
        b: Key of the other end (a ``Pose2`` if ``b_is_pose``, else a ``Point2``).
        b_is_pose: Whether ``b`` is a vehicle.
        measured_m: The horizontal range.
        bias: Key of the link's bias (a ``double``), if estimated.
        scale: Key of the common scale error (a ``double``), if estimated.

    Returns:
        The factor.
    """
    keys = [pose_a, b] + ([bias] if bias is not None else []) + ([scale] if scale is not None else [])

    def error(_: Any, values: Any, jacobians: Any) -> FloatArray:
        pa = values.atPose2(pose_a)
        pb = values.atPose2(b) if b_is_pose else None
        b_xy = np.array([pb.x(), pb.y()]) if pb is not None else np.asarray(values.atPoint2(b), dtype=np.float64)
        bias_m = values.atDouble(bias) if bias is not None else 0.0
        s = values.atDouble(scale) if scale is not None else 0.0
        err, d_a, d_b, r = range_residual(np.array([pa.x(), pa.y()]), b_xy, measured_m, bias_m, s)
        if jacobians is not None:
            # A Pose2's tangent is (body x, body y, theta): world gradients turn into the body frame.
            jacobians[0] = np.array([[*(d_a @ _rotation(pa.theta())), 0.0]])
            jacobians[1] = np.array([[*(d_b @ _rotation(pb.theta())), 0.0]]) if pb is not None else d_b.reshape(1, 2)
            extra = 2
            if bias is not None:
                jacobians[extra] = np.ones((1, 1))
                extra += 1
            if scale is not None:
                jacobians[extra] = np.array([[r]])
        return np.array([err])

    return gtsam.CustomFactor(noise, gtsam.KeyVector(keys), error)

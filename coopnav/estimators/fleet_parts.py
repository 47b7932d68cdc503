"""The fleet graph's parts: its configuration, result records and range factors.

Split from :mod:`coopnav.estimators.fleet_graph` so that module holds only the
graph's bookkeeping and its solvers. Noise models and solver settings are
:mod:`coopnav.estimators.graph_parts`'s, shared with the two-vehicle graph.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import gtsam
import numpy as np

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.graph_parts import Mode, Robust, check_odometry_sigmas
from coopnav.frames import FloatArray
from coopnav.models import slant_range
from coopnav.trajectory import Trajectory as Trajectory  # noqa: PLC0414 - re-exported: fleet_graph imports it here

Factorization = Literal["QR", "CHOLESKY"]
_MODES = ("batch", "isam2", "fixed-lag")
_KERNELS = ("none", "huber", "cauchy", "tukey")
_BEACON_DIMS = (2, 3)  # (north, east) or (north, east, depth)


@dataclass(frozen=True, slots=True)
class FleetGraphConfig:
    """Settings of the fleet factor graph.

    Attributes:
        mode: ``"batch"`` (Levenberg-Marquardt over everything, started from the
            incremental solution), ``"isam2"`` or ``"fixed-lag"``.
        beacons: Fixed nodes: name -> ``(north, east)`` or ``(north, east, depth)`` (m).
        beacon_sigma_m: One-sigma of the beacons' known positions (their tight prior).
        origin_sigma_m: One-sigma of each vehicle's DR origin position.
        origin_heading_sigma_deg: One-sigma of each vehicle's heading at its DR origin: a
            constant compass bias only turns the whole DR track about its origin, so this
            is the compass bias's prior.
        along_sigma_frac: White DR error along track per metre travelled.
        cross_sigma_frac: White DR error across track per metre travelled.
        heading_walk_deg_per_sqrt_h: Random walk of the heading error (a slowly varying
            compass or gyro bias) between keyframes.
        range_sigma_m: Range sigma (``None``: each range's own ``sigma_m``).
        robust: Robust kernel on the ranges.
        robust_k: Kernel width in range sigmas.
        range_bias: Estimate an additive range bias per link (a vehicle-beacon or
            vehicle-vehicle pair): a transponder delay, or what a plain range misses.
        range_bias_sigma_m: Zero-mean prior one-sigma of each link's bias.
        range_scale: Estimate one range scale error ``s`` common to every link (measured
            ``(1 + s)`` times the true range: a sound-speed, or radio time-base, error).
        range_scale_sigma: Zero-mean prior one-sigma of ``s``.
        warmup_ranges: Incremental modes: solve the first this many ranges with
            Levenberg-Marquardt before iSAM2 takes over (GTSAM's Plaza example
            uses 150): range-only starts are strongly nonlinear.
        update_every: Incremental modes: ranges gathered per solver update.
        lag_s: Window of the fixed-lag smoother.
        factorization: iSAM2's: ``"QR"`` (robust to the ill-conditioning of hours of nearly
            rigid odometry without absolute anchors) or ``"CHOLESKY"`` (faster; fine when
            beacons anchor the graph).
    """

    mode: Mode = "batch"
    beacons: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    beacon_sigma_m: float = 1e-3
    origin_sigma_m: float = 1.0
    origin_heading_sigma_deg: float = 3.0
    along_sigma_frac: float = 0.002
    cross_sigma_frac: float = 0.001
    heading_walk_deg_per_sqrt_h: float = 0.5
    range_sigma_m: float | None = None
    # Cauchy at its 95 %-efficiency width: the two-vehicle graph's choice (kernels benchmark).
    robust: Robust = "cauchy"
    robust_k: float = 2.3849
    range_bias: bool = False
    range_bias_sigma_m: float = 5.0
    range_scale: bool = False
    range_scale_sigma: float = 0.1
    warmup_ranges: int = 0
    update_every: int = 1
    lag_s: float = 600.0
    factorization: Factorization = "QR"

    def __post_init__(self) -> None:
        if self.mode not in _MODES:
            raise ConfigError(f"mode={self.mode!r}: choose 'batch', 'isam2' or 'fixed-lag'")
        if self.robust not in _KERNELS:
            raise ConfigError(f"robust={self.robust!r}: choose 'none', 'huber', 'cauchy' or 'tukey'")
        for name, where in self.beacons.items():
            if not name or len(where) not in _BEACON_DIMS:
                raise ConfigError(f"beacons[{name!r}]={where!r}: give a named (north, east) or (north, east, depth)")
            for axis, v in zip(("north", "east", "depth"), where, strict=False):
                validate.finite(f"beacons[{name!r}].{axis}", v, "m")
        validate.positive("beacon_sigma_m", self.beacon_sigma_m, "m")
        validate.positive("origin_sigma_m", self.origin_sigma_m, "m")
        validate.in_range("origin_heading_sigma_deg", self.origin_heading_sigma_deg, 1e-6, 360.0, "deg")
        check_odometry_sigmas(self)
        if self.range_sigma_m is not None:
            validate.positive("range_sigma_m", self.range_sigma_m, "m")
        validate.positive("robust_k", self.robust_k)
        validate.positive("range_bias_sigma_m", self.range_bias_sigma_m, "m")
        validate.in_range("range_scale_sigma", self.range_scale_sigma, 1e-9, 0.5)
        validate.int_at_least("warmup_ranges", self.warmup_ranges, 0)
        validate.int_at_least("update_every", self.update_every, 1)
        validate.positive("lag_s", self.lag_s, "s")
        if self.factorization not in ("QR", "CHOLESKY"):
            raise ConfigError(f"factorization={self.factorization!r}: choose 'QR' or 'CHOLESKY'")

    def origin_sigmas(self) -> FloatArray:
        """``(north, east, heading)`` one-sigmas of each DR origin's prior."""
        s = self.origin_sigma_m
        return np.array([s, s, math.radians(self.origin_heading_sigma_deg)])

    def beacon_depth(self, name: str) -> float:
        """A beacon's depth (0 when only its horizontal position is given)."""
        where = self.beacons[name]
        return float(where[2]) if len(where) > _BEACON_DIMS[0] else 0.0


@dataclass(frozen=True, slots=True)
class FleetSolution:
    """The fleet graph's estimate.

    Attributes:
        trajectories: Vehicle -> its track at its keyframes.
        biases_m: Link (``"a~b"``, names sorted) -> estimated range bias (m; empty without ``range_bias``).
        range_scale: The estimated common range scale error (``None`` without ``range_scale``).
    """

    trajectories: Mapping[str, Trajectory]
    biases_m: Mapping[str, float]
    range_scale: float | None


def link_name(a: str, b: str) -> str:
    """The name of the link between two nodes, whichever ranged to whichever."""
    first, second = sorted((a, b))
    return f"{first}~{second}"


def range_residual(
    a: FloatArray, b: FloatArray, measured_m: float, bias_m: float = 0.0, scale: float = 0.0
) -> tuple[float, FloatArray, FloatArray, float]:
    """The range factor's error ``(1 + s) |a - b| + bias - z`` and its Jacobians.

    Written on :func:`coopnav.models.slant_range` (with the depth already projected
    out), so the EKF and the custom factor share one model.

    Args:
        a: ``(north, east)`` of one end.
        b: ``(north, east)`` of the other.
        measured_m: Measured (horizontal) range ``z``.
        bias_m: Range bias.
        scale: Range scale error ``s``.

    Returns:
        ``(error, d_a, d_b, r)``: the error, its gradients with respect to ``a``
        and ``b`` (shape ``(2,)``), and the geometric range (the gradient with
        respect to ``s``; the one with respect to the bias is 1).
    """
    pred = slant_range(a, b)
    r = float(pred.range_m)
    return (1.0 + scale) * r + bias_m - measured_m, (1.0 + scale) * pred.d_a, (1.0 + scale) * pred.d_b, r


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

"""The factor graph's parts: its configuration, noise models and solver settings.

Split from :mod:`coopnav.estimators.factor_graph` so the estimator module holds
only the graph's construction and its solvers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import gtsam
import numpy as np

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.estimators.protocol import Pair
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.models.drift import DriftPrior

Mode = Literal["batch", "isam2", "fixed-lag"]
Robust = Literal["none", "huber", "cauchy", "tukey"]
_SECONDS_PER_HOUR = 3600.0
#: Odometry sigmas never go below a millimetre / a thousandth of a degree, so a
#: zero-length increment keeps a well-conditioned (not infinite) information.
_MIN_SIGMA_M = 1e-3
_MIN_SIGMA_RAD = math.radians(1e-3)
#: Extra iSAM2 iterations after each new range (Gauss-Newton steps on the affected cliques).
_LM_TOL = 1e-12
_LM_MAX_ITERATIONS = 100
#: Gauss-Newton polish: a few steps, as it converges quadratically from Levenberg-Marquardt's end.
_GN_MAX_ITERATIONS = 5
#: Relative cost growth still counted as rounding (the cost is a sum of ~1e4 terms near 1).
_ROUNDING = 1e-9


@dataclass(frozen=True, slots=True)
class FactorGraphConfig:
    """Settings of the factor-graph estimator.

    Attributes:
        pair: The two vehicles.
        mode: ``"batch"``, ``"isam2"`` or ``"fixed-lag"``.
        prior: Prior knowledge of each vehicle's DR error (origin position and heading).
        along_sigma_frac: White DR error along track per metre travelled.
        cross_sigma_frac: White DR error across track per metre travelled.
        heading_walk_deg_per_sqrt_h: Random walk of the compass bias.
        robust: Robust kernel on the ranges (default chosen by benchmark).
        robust_k: Kernel width in range sigmas (Cauchy's 95 %-efficiency width).
        range_sigma_m: Range sigma (``None``: each range's own ``sigma_m``).
        lag_s: Window of the fixed-lag smoother.
        report_sigma_m: Extra one-sigma (m, along and across track) on each
            increment of an LV track known only from its status reports: between
            reports its DR is extrapolated along the reported course, which misses
            the LV's turns and its settling onto each new track line.
        keep_history: Keep every factor (:meth:`FactorGraphEstimator.graph`),
            every DR sample and every range. ``False`` (incremental modes only)
            bounds the memory of a long mission onboard: the solver keeps its own
            factors, and in fixed-lag mode the DR samples, nodes and ranges
            (``inputs.ranges``, ``inputs.processed``) from before the window are
            dropped, so nothing can then be asked about times before the window.
    """

    pair: Pair = field(default_factory=Pair)
    mode: Mode = "batch"
    prior: DriftPrior = field(default_factory=DriftPrior)
    along_sigma_frac: float = 0.002
    cross_sigma_frac: float = 0.001
    heading_walk_deg_per_sqrt_h: float = 0.5
    # Chosen by `coopnav bench kernels` (benchmarks/results/kernels.md): Cauchy at its
    # 95 %-efficiency width kept the clean RMSE and the lowest RMSE with p = 0.4
    # spurious ranges; Tukey's hard rejection fell into wrong minima.
    robust: Robust = "cauchy"
    robust_k: float = 2.3849
    range_sigma_m: float | None = None
    lag_s: float = 600.0
    # About the LV's turn radius (1.5 m/s at 12 deg/s: 7 m) over two: how far a turn
    # between reports takes the LV from its extrapolated straight line, as one sigma.
    report_sigma_m: float = 1.0
    keep_history: bool = True

    def __post_init__(self) -> None:
        if self.mode not in ("batch", "isam2", "fixed-lag"):
            raise ConfigError(f"mode={self.mode!r}: choose 'batch', 'isam2' or 'fixed-lag'")
        if self.robust not in ("none", "huber", "cauchy", "tukey"):
            raise ConfigError(f"robust={self.robust!r}: choose 'none', 'huber', 'cauchy' or 'tukey'")
        check_odometry_sigmas(self)
        validate.positive("robust_k", self.robust_k)
        if self.range_sigma_m is not None:
            validate.positive("range_sigma_m", self.range_sigma_m, "m")
        validate.positive("lag_s", self.lag_s, "s")
        validate.non_negative("report_sigma_m", self.report_sigma_m, "m")
        if self.mode == "batch" and not self.keep_history:
            raise ConfigError("keep_history=False with mode='batch': the batch solve needs every factor; "
                              "use mode='isam2' or 'fixed-lag' for bounded memory")  # fmt: skip


def tight_lm() -> Any:
    """Levenberg-Marquardt run to the minimum, not GTSAM's default 1e-5 relative cost change."""
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(_LM_TOL)
    params.setAbsoluteErrorTol(_LM_TOL)
    params.setMaxIterations(_LM_MAX_ITERATIONS)
    return params


def polish(graph: gtsam.NonlinearFactorGraph, start: gtsam.Values) -> gtsam.Values:
    """The graph's minimum from a nearby start: tight Levenberg-Marquardt, then Gauss-Newton steps.

    Near the minimum these graphs are badly conditioned (a common rotation of
    both tracks is held only by the loose heading priors), and Levenberg-Marquardt
    stalls there with its damping at the upper bound wherever it happens to
    arrive: from two starts, micrometres to a tenth of a millimetre apart.
    Undamped Gauss-Newton steps (QR) from there reach the same minimum from
    any nearby start (measured within 0.4 um); they are kept only if the cost
    did not grow beyond rounding.

    Args:
        graph: The factors.
        start: A start near the minimum.

    Returns:
        The minimum.
    """
    lm = gtsam.LevenbergMarquardtOptimizer(graph, start, tight_lm()).optimize()
    params = gtsam.GaussNewtonParams()
    params.setLinearSolverType("MULTIFRONTAL_QR")
    params.setRelativeErrorTol(_LM_TOL)
    params.setAbsoluteErrorTol(_LM_TOL)
    params.setMaxIterations(_GN_MAX_ITERATIONS)
    gn = gtsam.GaussNewtonOptimizer(graph, lm, params).optimize()
    return gn if graph.error(gn) <= graph.error(lm) * (1.0 + _ROUNDING) else lm


def pose_of(p: DrPose) -> gtsam.Pose2:
    """A DR pose as a GTSAM ``Pose2`` (north, east, heading)."""
    return gtsam.Pose2(p.north, p.east, p.heading)


def range_noise(sigma: float, robust: Robust, k: float) -> Any:
    """The range factor's noise model, robust if asked.

    Args:
        sigma: One-sigma range noise (m).
        robust: The kernel.
        k: Its width in sigmas (the noise model is whitened first).

    Returns:
        A GTSAM noise model.
    """
    base = gtsam.noiseModel.Isotropic.Sigma(1, sigma)
    kernels: dict[str, Any] = {
        "huber": gtsam.noiseModel.mEstimator.Huber,
        "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
        "tukey": gtsam.noiseModel.mEstimator.Tukey,
    }
    if robust == "none":
        return base
    return gtsam.noiseModel.Robust.Create(kernels[robust].Create(k), base)


class OdometrySigmas(Protocol):
    """The DR-noise settings every graph and filter config carries (read by :func:`odometry_noise`)."""

    @property
    def along_sigma_frac(self) -> float:
        """White DR error along track per metre travelled."""
        ...

    @property
    def cross_sigma_frac(self) -> float:
        """White DR error across track per metre travelled."""
        ...

    @property
    def heading_walk_deg_per_sqrt_h(self) -> float:
        """Random walk of the compass bias (deg/sqrt(h))."""
        ...


def check_odometry_sigmas(cfg: OdometrySigmas) -> None:
    """Validate the three DR-noise settings every graph and filter config carries.

    Args:
        cfg: The config.

    Raises:
        ConfigError: Naming the bad value.
    """
    validate.positive("along_sigma_frac", cfg.along_sigma_frac)
    validate.positive("cross_sigma_frac", cfg.cross_sigma_frac)
    validate.non_negative("heading_walk_deg_per_sqrt_h", cfg.heading_walk_deg_per_sqrt_h, "deg/sqrt(h)")


def odometry_noise(cfg: OdometrySigmas, track: DrTrack, t0: float, t1: float, extra_m: float = 0.0) -> Any:
    """The noise of a DR increment between two nodes: grows with distance and, for heading, time.

    Args:
        cfg: The estimator's DR-noise settings.
        track: The vehicle's DR track.
        t0: The earlier node's time.
        t1: The later node's time.
        extra_m: Position sigma added in quadrature (m), for tracks not from full DR.

    Returns:
        A diagonal GTSAM noise model (along, across, heading) in the body frame.
    """
    dist = track.distance_between(t0, t1)
    walk = math.radians(cfg.heading_walk_deg_per_sqrt_h) * math.sqrt(max(t1 - t0, 0.0) / _SECONDS_PER_HOUR)
    sigmas = np.array([
        max(_MIN_SIGMA_M, math.hypot(cfg.along_sigma_frac * dist, extra_m)),
        max(_MIN_SIGMA_M, math.hypot(cfg.cross_sigma_frac * dist, extra_m)),
        max(_MIN_SIGMA_RAD, walk),
    ])  # fmt: skip
    return gtsam.noiseModel.Diagonal.Sigmas(sigmas)


#: iSAM2 relinearises variables that moved more than this (m or rad).
RELINEARIZE_THRESHOLD = 0.01


def incremental_smoother(mode: str, factorization: str, lag_s: float) -> Any:
    """The incremental solver of a graph: iSAM2, or iSAM2 in a fixed-lag window.

    Relinearisation is checked at every update, and any variable that moved more
    than a centimetre / 10 mrad is relinearised: range factors are strongly
    nonlinear while the drift is being found, and robust weights are refreshed
    only on relinearising.

    Args:
        mode: ``"fixed-lag"`` for ``IncrementalFixedLagSmoother``, anything else for ``ISAM2``.
        factorization: ``"QR"`` or ``"CHOLESKY"``.
        lag_s: The fixed-lag window (s).

    Returns:
        The GTSAM solver.
    """
    params = gtsam.ISAM2Params()
    params.relinearizeSkip = 1
    params.setRelinearizeThreshold(RELINEARIZE_THRESHOLD)
    params.setFactorization(factorization)
    if mode == "fixed-lag":
        return gtsam.IncrementalFixedLagSmoother(lag_s, params)
    return gtsam.ISAM2(params)

"""The EKF's settings and the prior covariance of its state."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.estimators.parts import Gate, InitConfig, OdometryNoise, RangeModel
from coopnav.estimators.protocol import Pair
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior

Model = Literal["offset", "drift"]
#: The state's dimension per model.
STATE_DIM: dict[str, int] = {"offset": 2, "drift": 6}

HxFunction = Callable[[FloatArray], FloatArray]
_SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True, slots=True)
class EkfConfig:
    """Settings of the EKF.

    Attributes:
        pair: The two vehicles.
        model: ``"offset"`` (state ``c``) or ``"drift"`` (state ``(o, theta)``).
        prior: Prior DR error: ``origin_sigma_m`` and ``offset_sigma_m`` (combined) for the
            correction at the origins, ``theta_sigma`` for the drift model's biases.
        ranges: The range model (its ``sigma_m``; this filter has no bias or scale state).
        gate: The innovation gate (``ungated_ranges`` is not used: the global start replaces a warm-up).
        init: The global initialisation, its re-checks and the ambiguity threshold.
        offset_rate_percent_dt: Offset model: growth of the correction's one-sigma
            per axis, in percent of the DR distance both vehicles travel between
            updates (variance increment ``(rate / 100 * distance)^2``).
        odometry: The DR noise; the drift model takes its compass-bias walk from
            ``heading_walk_deg_per_sqrt_h`` unless ``drift_walk_per_sqrt_s`` is given.
        drift_walk_per_sqrt_s: Drift model: random walk of each compass-bias component
            ``b`` of ``theta`` (variance increment ``walk^2 * dt``; ``b = -sin(beta)``, so a
            heading walk in rad/sqrt(s)). ``None``: ``odometry.heading_walk_deg_per_sqrt_h``
            (0.5 deg/sqrt(h) is 1.45e-4 rad/sqrt(s)). The default, 1e-6 (a constant bias), is
            by benchmark: over sim-correction's seeds 0-11 (constant compass biases) the EKF
            scored 2.3 m RMSE with it, 4.1 m with 3e-5 (0.1 deg/sqrt(h)) and 6.4 m with the
            derived 0.5 deg/sqrt(h).
        scale_walk_per_sqrt_s: Drift model: random walk of each speed-scale component ``a``.
        horizon_ranges: 0: each range is one iterated update. ``n > 0``: the newest ``n`` accepted
            ranges are refitted together at every update (:mod:`.horizon`), the older ones folded
            into an anchor prior. Off by default: on the robustness cases' turning paths it brings
            the final NEES into the chi-square interval only with the log's heading walk given as
            ``drift_walk_per_sqrt_s``, and on a straight parallel run it leaves the along-ring
            direction overconfident (the numbers are in :mod:`.horizon`).
        adapt_range_noise: Take the range sigma a check's window shows when the stated one
            cannot explain it (:mod:`.adaptive`; never below the stated sigma). Off by default:
            ``coopnav bench ekf-noise`` has it lower sim-correction's RMSE (3.91 -> 3.07 m over
            30 seeds) and use 99 % of noise-x10's ranges (32 % without), but leave two of that
            log's 8 seeds in a wrong early placement with a small covariance (NEES 6.6 -> 24.2),
            and in the ftl bench's EKF drift run it brought one collision (0 without).
    """

    pair: Pair = field(default_factory=Pair)
    model: Model = "drift"
    prior: DriftPrior = field(default_factory=DriftPrior)
    ranges: RangeModel = field(default_factory=RangeModel)
    gate: Gate = field(default_factory=Gate)
    init: InitConfig = field(default_factory=InitConfig)
    offset_rate_percent_dt: float = 3.0
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    drift_walk_per_sqrt_s: float | None = 1e-6
    scale_walk_per_sqrt_s: float = 1e-6
    horizon_ranges: int = 0
    adapt_range_noise: bool = False

    def __post_init__(self) -> None:
        if self.model not in STATE_DIM:
            raise ConfigError(f"model={self.model!r}: choose 'offset' or 'drift'")
        if self.ranges.has_unknowns:
            raise ConfigError("ranges.bias/ranges.scale: the pair EKF has no range bias or scale state; "
                              "use a factor graph (fg-*) for them")  # fmt: skip
        validate.non_negative("offset_rate_percent_dt", self.offset_rate_percent_dt, "%", limits.DISTANCE_PERCENT)
        walk = limits.UNIT_WALK_PER_SQRT_S
        if self.drift_walk_per_sqrt_s is not None:
            validate.non_negative("drift_walk_per_sqrt_s", self.drift_walk_per_sqrt_s, "1/sqrt(s)", walk)
        validate.non_negative("scale_walk_per_sqrt_s", self.scale_walk_per_sqrt_s, "1/sqrt(s)", walk)
        validate.int_at_least("horizon_ranges", self.horizon_ranges, 0)

    @property
    def state_dim(self) -> int:
        """The state's dimension."""
        return STATE_DIM[self.model]

    @property
    def theta_walk(self) -> FloatArray:
        """The random walk of ``(a_L, b_L, a_F, b_F)`` per sqrt(s)."""
        b = self.drift_walk_per_sqrt_s
        if b is None:
            b = math.radians(self.odometry.heading_walk_deg_per_sqrt_h) / math.sqrt(_SECONDS_PER_HOUR)
        a = self.scale_walk_per_sqrt_s
        return np.array([a, b, a, b])


def prior_covariance(config: EkfConfig) -> FloatArray:
    """The state's prior covariance: the origins' and the offset's variance, then ``theta``'s.

    The state's ``o`` is the correction at the DR origins, ``e_LV(0) - e_FV(0)``: the gauge
    vehicle's (the FV's) origin error, ``origin_sigma_m``, and the LV's, which is that plus
    the unknown offset (:meth:`~coopnav.models.drift.DriftPrior.offset_origin_sigmas`), so
    ``2 origin^2 + offset^2`` on each axis
    (:attr:`~coopnav.models.drift.DriftPrior.origin_correction_variance`), as the graphs' two
    origin priors and :func:`~coopnav.estimators.inputs.prior_estimate` have it.
    """
    prior = config.prior
    origin_var = prior.origin_correction_variance
    if config.model == "offset":
        return np.eye(2) * origin_var
    return np.diag([origin_var, origin_var, *np.square(prior.theta_sigma)])

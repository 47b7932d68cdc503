"""Settings of the follow-the-leader planner (thesis Ch. VI), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Literal

from coopnav import limits, validate
from coopnav.errors import ConfigError

_PERCENT = 100.0
_HALF = 0.5
OffsetRule = Literal["largest", "along"]
_OFFSET_RULES: tuple[OffsetRule, ...] = ("largest", "along")


@dataclass(frozen=True, slots=True)
class FtlConfig:
    """Settings of the follow-the-leader planner.

    Attributes:
        d_min_m: Minimum allowed distance between the vehicles, also the
            carrot's offset when both DR errors are zero (Eq. 27's ``d_min``;
            the thesis's workbench used 8 m). Must be > 0.
        lv_error_rate_percent_dt: The LV's DR error rate (% of distance
            travelled); 3 %DT is the thesis's worst case.
        fv_error_rate_percent_dt: The FV's DR error rate (% of distance travelled).
        fv_min_speed_mps: The FV's slowest commandable speed (ARIES: 1 m/s).
        fv_max_speed_mps: The FV's fastest commandable speed (ARIES: 2 m/s).
        safety_margin_m: Clearance beyond ``d_min_m`` that the safety rule keeps
            between a commanded point and the estimated LV position.
        offset_sigmas: With a running estimator and ``offset_rule="largest"``, the
            carrot is also moved this many one-sigmas of the correction's largest
            uncertainty astern (0: the thesis's Eq. 27 alone).
        offset_rule: How a running estimator's covariance widens the offset:
            ``"largest"``, ``offset_sigmas`` of its most uncertain direction whatever
            it is; ``"along"``, a chance constraint on the separation itself: only
            the uncertainty along the line between the vehicles can bring them
            together, so the carrot keeps the one-sided normal quantile of
            ``collision_probability`` times that sigma astern. Ranges measure that
            line directly, so it is the best-known direction of a range-aided
            estimate and the carrot can follow closer at the same risk.
        collision_probability: ``"along"``'s risk that the separation falls below
            ``d_min_m`` through the estimate's error alone (0 < p < 0.5).
        gap_gain_per_s: The FV never goes faster than the LV's speed plus this
            gain times its distance to the LV estimate beyond ``d_offset``: Eq. 32
            alone races the FV into the LV after a short leg, when the LV "has
            arrived" and the FV counts as late (1/s, >= 0; 0: Eq. 32 alone).
        starboard_m: A formation's offset: the carrot (and the end of the LV's track the FV
            completes) is also this far to starboard of the LV's leg (m; negative: to port;
            0: straight astern, the thesis's FTL).
    """

    d_min_m: float = 8.0
    lv_error_rate_percent_dt: float = 3.0
    fv_error_rate_percent_dt: float = 3.0
    fv_min_speed_mps: float = 1.0
    fv_max_speed_mps: float = 2.0
    safety_margin_m: float = 0.0
    offset_sigmas: float = 0.0
    offset_rule: OffsetRule = "largest"
    collision_probability: float = 1e-4
    # A 10 s time constant: the LOS lookahead (15 m) at the LV's 1.5 m/s, so the gap
    # closes no faster than the FV can settle onto the track.
    gap_gain_per_s: float = 0.1
    starboard_m: float = 0.0

    def __post_init__(self) -> None:
        validate.positive("d_min_m", self.d_min_m, "m")
        validate.in_range("lv_error_rate_percent_dt", self.lv_error_rate_percent_dt, 0.0, _PERCENT, "%")
        validate.in_range("fv_error_rate_percent_dt", self.fv_error_rate_percent_dt, 0.0, _PERCENT, "%")
        validate.non_negative("fv_min_speed_mps", self.fv_min_speed_mps, "m/s")
        validate.positive("fv_max_speed_mps", self.fv_max_speed_mps, "m/s")
        if self.fv_min_speed_mps > self.fv_max_speed_mps:
            raise ConfigError(
                f"fv_min_speed_mps={self.fv_min_speed_mps!r} exceeds fv_max_speed_mps="
                f"{self.fv_max_speed_mps!r}; the minimum speed must be <= the maximum"
            )
        validate.non_negative("safety_margin_m", self.safety_margin_m, "m")
        validate.non_negative("offset_sigmas", self.offset_sigmas)
        if self.offset_rule not in _OFFSET_RULES:
            raise ConfigError(f"offset_rule={self.offset_rule!r}; use one of {', '.join(_OFFSET_RULES)}")
        p = validate.finite("collision_probability", self.collision_probability)
        if not 0.0 < p < _HALF:
            raise ConfigError(f"collision_probability={p!r} must be > 0 and < 0.5 (a one-sided risk, e.g. 1e-4)")
        validate.non_negative("gap_gain_per_s", self.gap_gain_per_s, "1/s")
        validate.magnitude_at_most("starboard_m", self.starboard_m, limits.DISTANCE_M, "m")

    @property
    def separation_z(self) -> float:
        """The one-sided normal quantile of ``collision_probability`` (3.72 at 1e-4)."""
        return NormalDist().inv_cdf(1.0 - self.collision_probability)

    @property
    def clearance_m(self) -> float:
        """The distance the safety rule keeps from the LV: ``d_min_m + safety_margin_m``."""
        return self.d_min_m + self.safety_margin_m

    def slot_distance(self, d_offset: float) -> float:
        """The FV's distance from the LV's waypoint at its carrot: ``d_offset`` astern, ``starboard_m`` abeam (m)."""
        return math.hypot(d_offset, self.starboard_m)

"""Configuration of the MATLAB correction study: the thesis's Table 1, validated."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from coopnav import limits, validate
from coopnav.correction import THESIS_LAYOUTS, TestPointLayout, auto_transit_time
from coopnav.errors import ConfigError
from coopnav.frames import FloatArray

#: The automatic data collection's compass biases (Sec. V.D): LV 0 to -3 deg and
#: FV 0 to +3 deg in 0.5 deg steps, 7 x 7 = 49 runs.
AUTO_BIAS_STEPS = 7
AUTO_BIAS_STEP_DEG = 0.5
AUTO_LV_BIASES_DEG: tuple[float, ...] = tuple(-AUTO_BIAS_STEP_DEG * i for i in range(AUTO_BIAS_STEPS))
AUTO_FV_BIASES_DEG: tuple[float, ...] = tuple(AUTO_BIAS_STEP_DEG * i for i in range(AUTO_BIAS_STEPS))

#: How repeated corrections carry the error into the next round.
#: ``"matlab"``: as Appendix B, the LV restarts with forced error ``-residual``.
#: ``"continuous"``: the LV restarts with the full relative error the previous
#: round ended with, so DR error keeps accumulating as it would at sea.
RepeatModel = Literal["matlab", "continuous"]


@dataclass(frozen=True, slots=True)
class StudyConfig:
    """One setting of the correction study (every field of the thesis's Table 1).

    Attributes:
        speed_mps: LV speed before and during the correction.
        heading_deg: LV heading.
        lv_bias_deg: LV compass bias, or ``None`` for the automatic sweep.
        fv_bias_deg: FV compass bias, or ``None`` for the automatic sweep.
        dr_time_s: Time the LV dead-reckons before the correction starts.
        transit_time_s: Time between TPs, or ``None`` for the thesis's rule.
        delay_s: Comms/ranging delay at each TP.
        p_spurious: Probability that a range is spurious.
        max_spurious_m: Largest spurious range error (uniform, random sign).
        iterations: Independent repetitions of every bias combination.
        test_points: The TP layout in the LV frame.
        forced_error_m: Forced initial LV error ``(north, east)``.
        corrections: Number of successive corrections.
        seed: Seed of the one random generator.
        repeat_model: How repeated corrections carry the error (see ``RepeatModel``).
    """

    speed_mps: float = 1.5
    heading_deg: float = 0.0
    lv_bias_deg: float | None = None
    fv_bias_deg: float | None = None
    dr_time_s: float = 1800.0
    transit_time_s: float | None = None
    delay_s: float = 0.0
    p_spurious: float = 0.0
    max_spurious_m: float = 0.0
    iterations: int = 1
    test_points: TestPointLayout = field(default_factory=lambda: THESIS_LAYOUTS["fig46"])
    forced_error_m: tuple[float, float] = (0.0, 0.0)
    corrections: int = 1
    seed: int = 0
    repeat_model: RepeatModel = "matlab"

    def __post_init__(self) -> None:
        validate.positive("speed_mps", self.speed_mps, "m/s", limits.SPEED_MPS)
        validate.in_range("heading_deg", self.heading_deg, -360.0, 360.0, "deg")
        for name in ("lv_bias_deg", "fv_bias_deg"):
            value = getattr(self, name)
            if value is not None:
                validate.in_range(name, value, -180.0, 180.0, "deg")
        validate.non_negative("dr_time_s", self.dr_time_s, "s", limits.DURATION_S)
        if self.transit_time_s is not None:
            validate.non_negative("transit_time_s", self.transit_time_s, "s", limits.DURATION_S)
        validate.non_negative("delay_s", self.delay_s, "s", limits.DURATION_S)
        validate.in_range("p_spurious", self.p_spurious, 0.0, 1.0)
        validate.non_negative("max_spurious_m", self.max_spurious_m, "m", limits.DISTANCE_M)
        validate.int_at_least("iterations", self.iterations, 1, limits.STUDY_RANGES)
        validate.int_at_least("corrections", self.corrections, 1, limits.STUDY_CORRECTIONS)
        validate.int_at_least("seed", self.seed, 0)
        if len(self.forced_error_m) != 2:
            raise ConfigError(f"forced_error_m={self.forced_error_m!r} must be (north, east)")
        for i, v in enumerate(self.forced_error_m):
            validate.magnitude_at_most(f"forced_error_m[{i}]", v, limits.DISTANCE_M, "m")
        if self.repeat_model not in ("matlab", "continuous"):
            raise ConfigError(f"repeat_model={self.repeat_model!r}: use 'matlab' or 'continuous'")
        pairs, tps = len(self.bias_grid_deg()[0]), len(self.test_points.points)
        ranges = pairs * self.iterations * self.corrections * tps
        if ranges > limits.STUDY_RANGES.value:
            cap = limits.STUDY_RANGES
            raise ConfigError(
                f"iterations={self.iterations} x corrections={self.corrections} x {pairs} bias pairs x {tps} TPs "
                f"is {ranges} ranges, above the limit of {cap.value:g} ({cap.why}); "
                "give fewer iterations, corrections or TPs"
            )

    @property
    def heading_rad(self) -> float:
        """LV heading in radians."""
        return math.radians(self.heading_deg)

    def bias_grid_deg(self) -> tuple[FloatArray, FloatArray]:
        """The (LV, FV) compass-bias pairs of one iteration.

        A fixed bias is used as given; ``None`` sweeps that vehicle's automatic
        values, so both ``None`` gives the thesis's 49 combinations.

        Returns:
            LV biases and FV biases (degrees), equal length.
        """
        lv = AUTO_LV_BIASES_DEG if self.lv_bias_deg is None else (self.lv_bias_deg,)
        fv = AUTO_FV_BIASES_DEG if self.fv_bias_deg is None else (self.fv_bias_deg,)
        grid_lv, grid_fv = np.meshgrid(np.array(lv), np.array(fv), indexing="ij")
        return grid_lv.ravel(), grid_fv.ravel()

    def transit_times_s(self) -> FloatArray:
        """Time between each pair of consecutive TPs.

        The thesis's automatic rule (``auto_transit_time``) is applied to every
        consecutive pair; the MATLAB applied it to TP1-TP2 only and used zero for
        three or more TPs, which would make the multi-point study meaningless.

        Returns:
            ``K - 1`` transit times.
        """
        pts = self.test_points.horizontal
        if self.transit_time_s is not None:
            return np.full(len(pts) - 1, self.transit_time_s)
        return np.array([auto_transit_time(a, b, self.speed_mps) for a, b in itertools.pairwise(pts)])

"""The thesis's closed-form correction as a streaming estimator.

The FV needs TPs: points where it knows its position relative to the LV's
report (Eq. 14) and has a range. On a stream those are simply the ranges, each
with its ``d = FV DR - LV DR`` at its time. The estimator keeps the ranges of a
recent window and, at each new one, solves either the two-point correction
from the newest range and the window's range whose TP lies farthest from it
(the longest baseline: the thesis's dynamically determined TPs, Ch. IV.F.3.c),
or the multi-point correction over the whole window when it is not collinear.
The correction is a constant: that is the method's own assumption, and the
reason it suffers from DR error accumulated during the procedure.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from coopnav import validate
from coopnav.correction import multi_point_correction, two_point_correction
from coopnav.correction.result import Correction
from coopnav.errors import CoopnavError
from coopnav.estimators.inputs import RangeObs, RelativeInputs, prior_estimate
from coopnav.estimators.protocol import Pair
from coopnav.messages import Message, RelativeEstimate
from coopnav.models.drift import DriftPrior

_LOG = logging.getLogger(__name__)
#: The multi-point correction needs this many TPs.
_MULTI_POINT_MIN = 3
Method = Literal["two-point", "multi-point"]


@dataclass(frozen=True, slots=True)
class ClosedFormConfig:
    """Settings of the streaming closed-form estimator.

    Attributes:
        pair: The two vehicles.
        method: ``"two-point"`` or ``"multi-point"``.
        window_s: Ranges older than this (relative to the newest) are forgotten.
        min_baseline_m: A two-point solve needs TPs at least this far apart.
        prior: Used for the covariance before the first correction.
    """

    pair: Pair = field(default_factory=Pair)
    method: Method = "two-point"
    window_s: float = 600.0
    min_baseline_m: float = 50.0
    prior: DriftPrior = field(default_factory=DriftPrior)

    def __post_init__(self) -> None:
        validate.positive("window_s", self.window_s, "s")
        validate.positive("min_baseline_m", self.min_baseline_m, "m")


class ClosedFormEstimator:
    """Two-point or multi-point corrections over a window of ranges.

    Attributes:
        config: Its settings.
        inputs: The message stream, sorted into tracks and ranges.
        corrections: Every correction computed, with the time of its newest range.
        failed: Solves refused by the geometry (counted, logged).
        poor_geometry: Two-point solves whose LV lay outside the Matos optimal area.
    """

    def __init__(self, config: ClosedFormConfig | None = None) -> None:
        """Create the estimator.

        Args:
            config: Settings (defaults if not given).
        """
        self.config = config or ClosedFormConfig()
        self.smoothed = False
        self.inputs = RelativeInputs(self.config.pair)
        self.corrections: list[tuple[float, Correction]] = []
        self.failed = 0
        self.poor_geometry = 0
        self._window: deque[RangeObs] = deque()
        self._solved_with: set[float] = set()  # times of the ranges in a solved correction
        self._fix_time: float | None = None  # the newest correction's oldest range time
        # What the geometry offered, so that an estimator that never solved can say why.
        self._ranges_seen = 0
        self._longest_baseline_m = 0.0
        self._fullest_window = 0

    @property
    def ranges_used(self) -> int:
        """Ranges that took part in a solved correction (a range only waiting in the window informs nothing)."""
        return len(self._solved_with)

    def fix_time(self) -> float | None:
        """The time of the oldest range (TP) the newest correction used (``None`` before one)."""
        return self._fix_time

    def add(self, msg: Message) -> bool:
        """Take one message; a range is solved once the FV's DR covers its time.

        Args:
            msg: Any record of the stream.

        Returns:
            Whether it is used.
        """
        used = self.inputs.add(msg)
        for rng in self.inputs.take_ready():
            self._on_range(self.inputs.observation(rng))
        return used

    def finalize(self) -> None:
        """Nothing to do: each correction is final when solved."""

    def idle_reason(self) -> str | None:
        """Why no correction has been solved yet (``None`` once one has).

        Returns:
            One line: no range, the baseline or window that never sufficed, or the solves refused.
        """
        if self.corrections:
            return None
        if not self._ranges_seen:
            return "no range between the pair was ready (the FV's DR never reached a range's time)"
        cfg = self.config
        if cfg.method == "multi-point" and self._fullest_window < _MULTI_POINT_MIN:
            held = self._fullest_window
            return f"the {cfg.window_s:g} s window never held {_MULTI_POINT_MIN} ranges (at most {held})"
        if cfg.method == "two-point" and self._longest_baseline_m < cfg.min_baseline_m:
            return (f"the baseline never reached min_baseline_m={cfg.min_baseline_m:g} m "
                    f"(longest {self._longest_baseline_m:.1f} m)")  # fmt: skip
        # Enough ranges, so each solve was tried: the geometry (collinear or tangent TPs) refused them all.
        return f"the geometry refused every one of its {self.failed} solves (collinear or tangent TPs)"

    def _on_range(self, obs: RangeObs) -> None:
        self._ranges_seen += 1
        self._window.append(obs)
        while self._window[0].t < obs.t - self.config.window_s:
            self._window.popleft()
        self._fullest_window = max(self._fullest_window, len(self._window))
        prior = self.corrections[-1][1].vector if self.corrections else np.zeros(2)
        try:
            solved = self._solve(obs, prior)
        except CoopnavError as exc:
            self.failed += 1
            _LOG.debug("closed form at t=%.1f s refused: %s", obs.t, exc)
            return
        if solved is not None:
            used, correction = solved
            self._solved_with.update(used)
            self._fix_time = min(used)
            self.corrections.append((obs.t, correction))
            if correction.observability is not None and not correction.observability.optimal:
                self.poor_geometry += 1

    def _solve(self, newest: RangeObs, prior: np.ndarray) -> tuple[tuple[float, ...], Correction] | None:
        """The correction from the window and the times of the ranges it used (``None``: too few TPs)."""
        if self.config.method == "multi-point":
            if len(self._window) < _MULTI_POINT_MIN:
                return None
            pts = [o.d for o in self._window]
            used = tuple(o.t for o in self._window)
            return used, multi_point_correction(
                pts, [o.range_m for o in self._window], depths_m=[o.dz_m for o in self._window],
                range_sigma_m=newest.sigma_m,
            )  # fmt: skip
        far = max(self._window, key=lambda o: math.dist(o.d, newest.d))
        baseline = math.dist(far.d, newest.d)
        self._longest_baseline_m = max(self._longest_baseline_m, baseline)
        if baseline < self.config.min_baseline_m:
            return None
        used = (far.t, newest.t)
        # The older range is TP1 and the newest TP2, as in the thesis's procedure.
        return used, two_point_correction(
            far.d, newest.d, far.range_m, newest.range_m, depth1_m=far.dz_m, depth2_m=newest.dz_m,
            prior=prior, range_sigma_m=newest.sigma_m, warn_geometry=False,
        )  # fmt: skip

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The latest correction at or before ``t`` (a constant until the next one).

        Args:
            t: Time (s); default the newest correction's.

        Returns:
            The estimate; before any correction, zero with the prior's covariance and ``status="prior"``.
        """
        usable = [c for c in self.corrections if t is None or c[0] <= t]
        when = (usable[-1][0] if usable else self.inputs.fv.last_t) if t is None else t
        if not usable:
            return prior_estimate(self.inputs, self.config.prior, t)
        latest = usable[-1][1]
        if not all(map(math.isfinite, latest.covariance)):
            # Tangent range circles: keep the number, but say only the prior bounds it.
            cov = prior_estimate(self.inputs, self.config.prior, when).covariance
            return RelativeEstimate(when, latest.north, latest.east, cov)
        return latest.as_estimate(when)

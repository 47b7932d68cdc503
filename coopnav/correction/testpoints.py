"""Test points (TPs): preprogrammed in the LV frame, placed by the LV's report.

The FV is programmed with TPs as if the LV sat at the origin pointing north
(``(north, east, down)`` in metres). During the procedure it rotates them by
the LV's reported course and translates them by the LV's reported position
(thesis Eqs. 12-13), flies there, and records its own DR position relative to
the LV's reported position (Eq. 14). Those relative positions, not the
programmed ones, are what the corrections use.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import ArrayLike, FloatArray, rotate

_LOG = logging.getLogger(__name__)

#: The thesis's margin on the worst-case (L1) transit between TPs, "to account
#: for turns" (Appendix B, ``getTPTransitTime``).
TURN_MARGIN = 1.05


@dataclass(frozen=True, slots=True)
class TestPointLayout:
    """A preprogrammed TP layout in the LV frame (LV at origin, pointing north).

    Attributes:
        points: ``(north, east, down)`` of each TP in metres, in visiting order.
            ``down`` is the FV's depth below the LV's at that TP.
        name: A short label (e.g. ``"fig46"``).
    """

    __test__ = False  # not a pytest test class despite the name

    points: tuple[tuple[float, float, float], ...]
    name: str = "custom"

    def __post_init__(self) -> None:
        if len(self.points) < 2:
            raise ConfigError(f"test points {self.points!r}: need at least 2 TPs")
        for i, p in enumerate(self.points, start=1):
            if len(p) != 3 or not all(math.isfinite(v) for v in p):
                raise ConfigError(f"TP{i}={p!r} must be three finite numbers (north, east, down)")
            for axis, v in zip(("north", "east", "down"), p, strict=True):
                validate.magnitude_at_most(f"TP{i} {axis}", v, limits.DISTANCE_M, "m")

    @classmethod
    def from_pairs(cls, pairs: ArrayLike, name: str = "custom") -> TestPointLayout:
        """Build a layout from ``(north, east)`` or ``(north, east, down)`` rows.

        Args:
            pairs: Rows of TP coordinates in metres.
            name: Layout label.

        Returns:
            The layout, with ``down`` 0 where not given.
        """
        arr = np.atleast_2d(np.asarray(pairs, dtype=np.float64))
        if arr.shape[1] == 2:
            arr = np.hstack([arr, np.zeros((arr.shape[0], 1))])
        return cls(tuple((float(n), float(e), float(d)) for n, e, d in arr), name)

    @property
    def horizontal(self) -> FloatArray:
        """TP ``(north, east)`` positions, shape ``(K, 2)``."""
        return np.array([p[:2] for p in self.points], dtype=np.float64)

    @property
    def depths(self) -> FloatArray:
        """TP depths below the LV, shape ``(K,)``."""
        return np.array([p[2] for p in self.points], dtype=np.float64)


def _layout(name: str, *pairs: tuple[float, float]) -> TestPointLayout:
    return TestPointLayout(tuple((n, e, 0.0) for n, e in pairs), name)


#: The thesis's six two-point layouts (Figs. 37-42) and the study's default
#: follow-the-leader layout (Fig. 46: a 200 m baseline 200 m behind the LV).
#: The figures show shapes, not numbers; these use a 100 m abeam offset and
#: +-100 m along track for the parallel-track layouts.
THESIS_LAYOUTS: dict[str, TestPointLayout] = {
    "fig37": _layout("fig37", (-100.0, -100.0), (100.0, -100.0)),  # port, TP1 behind
    "fig38": _layout("fig38", (100.0, -100.0), (-100.0, -100.0)),  # port, TP1 ahead
    "fig39": _layout("fig39", (-100.0, 100.0), (100.0, 100.0)),  # starboard, TP1 behind
    "fig40": _layout("fig40", (100.0, 100.0), (-100.0, 100.0)),  # starboard, TP1 ahead
    "fig41": _layout("fig41", (-200.0, 100.0), (-200.0, -100.0)),  # FTL, TP1 starboard
    "fig42": _layout("fig42", (-200.0, -100.0), (-200.0, 100.0)),  # FTL, TP1 port
    "fig46": _layout("fig46", (-200.0, 100.0), (-200.0, -100.0)),  # study default
}


def place_test_points(layout_ne: ArrayLike, lv_position: ArrayLike, lv_course: ArrayLike) -> FloatArray:
    """Rotate and translate LV-frame TPs to the LV's reported pose (Eqs. 12-13).

    Args:
        layout_ne: LV-frame TP ``(north, east)``, shape ``(K, 2)``.
        lv_position: The LV's reported ``(north, east)``, shape ``S + (2,)``.
        lv_course: The LV's reported course (rad), shape ``S``.

    Returns:
        TP positions in NED, shape ``S + (K, 2)``.
    """
    course = np.asarray(lv_course, dtype=np.float64)
    rotated = rotate(np.asarray(layout_ne, dtype=np.float64), course[..., None])
    return np.asarray(np.asarray(lv_position, dtype=np.float64)[..., None, :] + rotated)


def relative_test_point(fv_estimate: ArrayLike, lv_estimate: ArrayLike) -> FloatArray:
    """A TP's position relative to the LV from both DR estimates (Eq. 14).

    Args:
        fv_estimate: The FV's DR ``(north, east)`` when the range was taken.
        lv_estimate: The LV's reported ``(north, east)`` at the same time.

    Returns:
        ``fv_estimate - lv_estimate``, broadcast shape.
    """
    return np.asarray(np.asarray(fv_estimate, dtype=np.float64) - np.asarray(lv_estimate, dtype=np.float64))


def auto_transit_time(tp_from: ArrayLike, tp_to: ArrayLike, lv_speed_mps: float) -> float:
    """The thesis's automatic time between TPs (Appendix B, ``getTPTransitTime``).

    The worst-case route between two TPs runs along the LV-frame axes (their L1
    distance); at the LV's speed plus the 5 % turn margin that is the time
    allowed. The FV is assumed to be faster than the LV, so this is generous.

    Args:
        tp_from: LV-frame ``(north, east)`` of the TP being left.
        tp_to: LV-frame ``(north, east)`` of the next TP.
        lv_speed_mps: The LV's speed (m/s, > 0).

    Returns:
        The transit time in seconds.

    Raises:
        ConfigError: If the speed is not positive.
    """
    if not lv_speed_mps > 0.0:
        raise ConfigError(f"speed={lv_speed_mps!r} m/s: the automatic TP transit time needs a speed > 0")
    l1 = float(np.sum(np.abs(np.asarray(tp_to, dtype=np.float64) - np.asarray(tp_from, dtype=np.float64))))
    return l1 / lv_speed_mps * TURN_MARGIN


@dataclass(frozen=True, slots=True)
class ObservabilityReport:
    """Where the LV sits relative to a two-TP baseline (Matos 1999 optimal area).

    The optimal area is a rectangle beside the baseline: distance from the
    baseline between 1/4 and 1 baseline length, and along the baseline within
    the baseline's own extent.

    Attributes:
        baseline_m: Distance between the two TPs.
        distance_m: Perpendicular distance of the LV from the baseline line.
        along_m: Offset of the LV's foot point from the baseline midpoint.
        distance_ratio: ``distance_m / baseline_m``.
        optimal: Whether the LV lies in the optimal area.
    """

    baseline_m: float
    distance_m: float
    along_m: float
    distance_ratio: float
    optimal: bool

    def describe(self) -> str:
        """A one-line summary with the numbers."""
        return (
            f"LV {self.distance_m:.1f} m from a {self.baseline_m:.1f} m baseline "
            f"(ratio {self.distance_ratio:.2f}, optimal 0.25-1.00) and {self.along_m:.1f} m "
            f"along it from its midpoint (optimal within {self.baseline_m / 2:.1f} m)"
        )


def check_observability(
    tp1: ArrayLike, tp2: ArrayLike, lv: ArrayLike = (0.0, 0.0), *, warn: bool = True
) -> ObservabilityReport:
    """Check the LV's position against the Matos optimal area of a TP baseline.

    Logs a warning with the numbers when the LV is outside the optimal area.

    Args:
        tp1: ``(north, east)`` of TP1.
        tp2: ``(north, east)`` of TP2.
        lv: ``(north, east)`` of the LV (the origin of LV-relative TPs).
        warn: Log the warning (callers that count instead pass False).

    Returns:
        The report.
    """
    a, b, p = (np.asarray(v, dtype=np.float64) for v in (tp1, tp2, lv))
    base = b - a
    length = float(np.hypot(*base))
    if length == 0.0:
        report = ObservabilityReport(0.0, float(np.hypot(*(p - a))), 0.0, math.inf, False)
    else:
        u = base / length
        rel = p - (a + b) / 2.0
        along = float(rel @ u)
        dist = abs(float(rel[0] * u[1] - rel[1] * u[0]))
        ratio = dist / length
        optimal = 0.25 <= ratio <= 1.0 and abs(along) <= length / 2.0
        report = ObservabilityReport(length, dist, along, ratio, optimal)
    if warn and not report.optimal:
        _LOG.warning("TP geometry outside the Matos optimal area: %s", report.describe())
    return report

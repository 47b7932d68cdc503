"""The CMU Plaza datasets' quirks, found in the data and reported, and the range screening.

Quirks, each detected by the loader (not assumed) and reported in
:class:`PlazaQuirks`:

1. Plaza1's TD is not in time order (two blocks jump back, by 64 s and 50 s):
   sorted (stable), the backward jumps and the rows moved counted, a warning logged.
2. Plaza1's GT heading column equals the DR heading: there is no heading truth,
   only position truth. Detected, flagged ``gt_heading_is_truth=False``; its
   :class:`~coopnav.messages.GroundTruth` headings are the DR's, use them for nothing.
3. Plaza1's ``DRp`` positions do not follow its own increments (42 m apart at
   worst): DR is always recomputed from ``DR`` and the GT start pose, and the
   largest ``DRp`` deviation from it is reported.
4. Plaza2's GT heading is offset by pi from the DR's frame at t0 (GTSAM's
   example starts at ``Pose2(-34.2086, 45.3008, pi - 2.0211)``): the start
   heading is the GT heading plus ``k * pi``, ``k`` chosen by which candidate's
   DR matches the first metres of GT; the least-squares start heading over that
   stretch is reported too, and GT headings are turned into the DR's frame.
5. Ranges read about 2.8 m long against GT: the median residual, overall and
   per beacon, is reported, and so is a least-squares range scale (residual =
   scale x range), which explains it better (see ``range_scale_fit``).
6. Plaza2 has one range before the first DR increment. The DR track starts at
   GT's extra first row (the start pose, 0.1 s before the first increment), so
   such a range falls inside the track and is kept, interpolated; it is counted.
   A range before the start pose or after the last DR sample would be dropped
   and counted (there are none).

Ranges that are NaN, negative, absurdly long or to a beacon not in ``TL`` are
rejected and counted by reason.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from coopnav.frames import FloatArray
from coopnav.messages import RangeMeasurement

_LOG = logging.getLogger(__name__)

#: The robot's name in the stream, and the beacons' prefix (``beacon<id>`` from TL's ids).
VEHICLE = "robot"
BEACON_PREFIX = "beacon"
#: A range longer than this many times the beacons' largest separation would put the robot
#: far outside the site: it is rejected as absurd (the longest real one is 1.05 x the span).
_ABSURD_SPAN_FACTOR = 2.0
#: The start-heading check compares DR with GT over the first metres of travel: far enough
#: that a heading off by pi puts DR metres from GT, short enough that gyro drift adds little.
START_FIT_M = 10.0


@dataclass(frozen=True, slots=True)
class PlazaQuirks:
    """What the loader found and did about each of the dataset's quirks (module docstring, 1-6).

    Attributes:
        td_rows: Range rows read.
        td_backward_jumps: Times a range row is older than the row before it (quirk 1).
        td_rows_moved: Rows the stable sort moved (quirk 1).
        gt_heading_is_truth: False when GT's heading column is the DR heading (quirk 2).
        drp_max_deviation_m: Largest distance of ``DRp`` from the DR recomputed here (quirk 3).
        drp_consistent: Whether that is within a metre.
        gt_start_heading_rad: GT's heading column at t0.
        start_heading_offset_rad: ``0`` or ``pi``: added to GT headings (quirk 4).
        start_heading_rad: The DR start heading used (GT's plus the offset, wrapped).
        start_heading_fit_rad: The least-squares start heading over the first metres of GT.
        range_residual_median_m: Median of measured minus GT range, all beacons (quirk 5).
        range_residual_median_by_beacon_m: The same per beacon.
        range_scale_fit: Least-squares ``k`` of ``residual = k * range`` (all beacons).
        range_residual_sigma_m: Standard deviation of the residual left after that scale.
        ranges_before_first_increment: Ranges between the start pose and the first DR
            increment, kept and interpolated (quirk 6).
        ranges_dropped_outside_dr: Ranges before the start pose or after the last DR sample, dropped.
        ranges_rejected: Ranges rejected, by reason (``nan``, ``negative``, ``absurd``, ``unknown_beacon``).
        ranges_kept: Ranges in the stream.
        notes: One line per quirk, for a report.
    """

    td_rows: int
    td_backward_jumps: int
    td_rows_moved: int
    gt_heading_is_truth: bool
    drp_max_deviation_m: float
    drp_consistent: bool
    gt_start_heading_rad: float
    start_heading_offset_rad: float
    start_heading_rad: float
    start_heading_fit_rad: float
    range_residual_median_m: float
    range_residual_median_by_beacon_m: Mapping[str, float]
    range_scale_fit: float
    range_residual_sigma_m: float
    ranges_before_first_increment: int
    ranges_dropped_outside_dr: int
    ranges_rejected: Mapping[str, int]
    ranges_kept: int
    notes: tuple[str, ...]


def integrate_dr(start: tuple[float, float, float], increments: FloatArray) -> FloatArray:
    """Integrate DR increments the dataset's way: ``x += d cos(th); y += d sin(th); th += dth``.

    Args:
        start: ``(north, east, heading)`` before the first increment.
        increments: Shape ``(m, 2)`` or more columns: ``delta distance, delta heading`` in the
            last two.

    Returns:
        ``(m + 1, 3)``: ``north, east, heading`` at the start and after each increment
        (heading not wrapped, as the dataset's own integration leaves it).
    """
    d, dth = increments[:, -2], increments[:, -1]
    heading = start[2] + np.concatenate([[0.0], np.cumsum(dth)])
    before = heading[:-1]  # each step moves along the heading held before its turn
    north = start[0] + np.concatenate([[0.0], np.cumsum(d * np.cos(before))])
    east = start[1] + np.concatenate([[0.0], np.cumsum(d * np.sin(before))])
    return np.stack([north, east, heading], axis=-1)


def start_fit(gt: FloatArray, dr: FloatArray, heading: float) -> tuple[float, float]:
    """RMSE of DR started at ``heading`` against GT over the first metres, and the best extra turn.

    Returns:
        ``(rmse_m, turn_rad)``: the turn about the start that best aligns the DR
        displacements with GT's there (2-D Procrustes without translation).
    """
    step = np.hypot(np.diff(gt[:, 1]), np.diff(gt[:, 2]))
    reach = int(np.searchsorted(np.cumsum(step), START_FIT_M)) + 2
    track = integrate_dr((float(gt[0, 1]), float(gt[0, 2]), heading), dr[: reach - 1, 1:])
    g = gt[:reach, 1:3] - gt[0, 1:3]
    p = track[:, :2] - track[0, :2]
    rmse = float(np.sqrt(np.mean(np.sum((g - p) ** 2, axis=1))))
    turn = math.atan2(float(np.sum(p[:, 0] * g[:, 1] - p[:, 1] * g[:, 0])), float(np.sum(p * g)))
    return rmse, turn


class RangeStats(NamedTuple):
    """What screening the ranges counted: rejections by reason, ranges outside DR, ranges before its first step."""

    rejected: Counter[str]
    outside: int
    before_first_increment: int


def screen_ranges(
    td: FloatArray, times: FloatArray, beacons: Mapping[str, tuple[float, float]], sigma_m: float
) -> tuple[list[RangeMeasurement], RangeStats]:
    """Valid ranges inside the DR span as messages, and what was counted on the way (quirk 6).

    Args:
        td: ``TD`` rows in time order: ``t, sender, beacon id, range``.
        times: The DR track's times (the start pose first).
        beacons: Beacon name -> ``(north, east)``.
        sigma_m: The one-sigma written into each range.

    Returns:
        The ranges kept, and the counts of those rejected (by reason) or outside the track.
    """
    pos = np.array(list(beacons.values()))
    span = float(np.max(np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))))
    absurd = _ABSURD_SPAN_FACTOR * span
    rejected: Counter[str] = Counter()
    out: list[RangeMeasurement] = []
    outside = before_first = 0
    for t, _sender, beacon_id, rng in td.tolist():
        dst = f"{BEACON_PREFIX}{int(beacon_id)}" if math.isfinite(beacon_id) else "?"
        reason = (
            "nan" if not (math.isfinite(rng) and math.isfinite(t)) else
            "negative" if rng < 0.0 else
            "absurd" if rng > absurd else
            "unknown_beacon" if dst not in beacons else ""
        )  # fmt: skip
        if reason:
            rejected[reason] += 1
            continue
        if not times[0] <= t <= times[-1]:
            outside += 1
            continue
        before_first += int(times.size > 1 and t < times[1])
        out.append(RangeMeasurement(t, VEHICLE, dst, rng, sigma_m))
    if rejected:
        _LOG.warning("rejected %d ranges: %s", sum(rejected.values()), dict(rejected))
    return out, RangeStats(rejected, outside, before_first)


def range_residuals(
    ranges: list[RangeMeasurement], times: FloatArray, gt: FloatArray, beacons: Mapping[str, tuple[float, float]]
) -> tuple[float, dict[str, float], float, float]:
    """Measured minus GT range (quirk 5): overall median, per-beacon medians, fitted scale, sigma after it.

    Args:
        ranges: The ranges kept.
        times: GT's times.
        gt: ``GT`` rows: ``t, x, y, heading``.
        beacons: Beacon name -> ``(north, east)``.

    Returns:
        ``(median_m, median_by_beacon_m, scale, sigma_m)`` (NaNs without ranges).
    """
    if not ranges:
        return math.nan, {}, math.nan, math.nan
    t = np.array([r.t for r in ranges])
    z = np.array([r.range_m for r in ranges])
    names = np.array([r.dst for r in ranges])
    where = np.array([beacons[r.dst] for r in ranges])
    north, east = np.interp(t, times, gt[:, 1]), np.interp(t, times, gt[:, 2])
    res = z - np.hypot(north - where[:, 0], east - where[:, 1])
    by_beacon = {b: float(np.median(res[names == b])) for b in sorted(set(names.tolist()))}
    scale = float(res @ z / (z @ z))
    return float(np.median(res)), by_beacon, scale, float(np.std(res - scale * z))

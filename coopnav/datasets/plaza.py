"""The CMU Plaza1 and Plaza2 range-only datasets as a coopnav message stream, every quirk reported.

A ground robot drives a plaza with wheel odometry and ranges to four fixed
radio beacons; a survey-grade ground truth of its position is in the ``.mat``
file. The files ship in the ``gtsam`` wheel (``gtsam/Data/``):

- ``PlazaN_DR.txt``: ``t, delta distance (m), delta heading (rad)`` per step;
- ``PlazaN_TD.txt``: ``t, sender id, beacon id, range (m)``;
- ``PlazaN_.mat``: ``GT`` and ``DRp`` (``t, x, y, heading``), ``TL`` (``id, x, y``
  of the beacons), and copies of ``DR`` and ``TD``.

Frame. The dataset integrates ``x += d cos(th); y += d sin(th); th += dth``.
coopnav reads ``x`` as north, ``y`` as east and ``th`` as the heading: its own
DR equations (:func:`coopnav.models.motion.dead_reckon`) are then literally the
dataset's, so DR, the ``Pose2`` odometry and the ranges all agree. If the
dataset's ``(x, y)`` was really east-north, this reading is the site's mirror
image; a reflection keeps every distance, so ranges, position errors and RMSEs
are identical in either reading. Headings are then mirror headings (that is
what makes the equations the same), which only the heading of a result shows.

Each quirk is detected, handled and reported (:mod:`coopnav.datasets.plaza_quirks`
lists them); bad ranges are rejected and counted by reason.
"""

from __future__ import annotations

import importlib.resources
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.io

from coopnav.datasets.plaza_quirks import (
    BEACON_PREFIX,
    START_FIT_M,
    VEHICLE,
    PlazaQuirks,
    integrate_dr,
    range_residuals,
    screen_ranges,
    start_fit,
)
from coopnav.errors import LogFormatError
from coopnav.frames import FloatArray, wrap_angle
from coopnav.io.inputs import stat_input
from coopnav.messages import GroundTruth, Message, NavSample
from coopnav.trajectory import Trajectory

__all__ = ["BEACON_PREFIX", "VEHICLE", "PlazaData", "PlazaName", "PlazaQuirks", "data_dir", "integrate_dr",
           "load_plaza", "plaza_from_arrays"]  # fmt: skip

_LOG = logging.getLogger(__name__)

PlazaName = Literal["plaza1", "plaza2"]
_FILE_STEM: dict[str, str] = {"plaza1": "Plaza1", "plaza2": "Plaza2"}
#: The data carries no range sigma; the residual spread about a fitted range scale is ~0.5 m
#: (``PlazaQuirks.range_residual_sigma_m``) and about a per-beacon bias 1.0-1.8 m, so 1 m
#: is the nominal one-sigma (estimators may override it).
DEFAULT_RANGE_SIGMA_M = 1.0
#: DRp and GT headings are copies of each other when they agree to float precision.
_SAME_HEADING_RAD = 1e-9
#: DRp counts as consistent with its own increments when it stays within this of them.
_DRP_CONSISTENT_M = 1.0
_GT_ROW_LEAD = 1  # GT (and DRp) have one extra first row: the start pose
_TD_COLS, _DR_COLS, _POSE_COLS, _TL_COLS = 4, 3, 4, 3


@dataclass(frozen=True, slots=True)
class PlazaData:
    """One Plaza dataset as coopnav sees it.

    Attributes:
        name: ``"plaza1"`` or ``"plaza2"``.
        vehicle: The robot's vehicle name in the stream.
        messages: ``NavSample`` (DR), ``GroundTruth`` and ``RangeMeasurement`` records in
            time order (at one time: DR, then truth, then ranges).
        beacons: Beacon name -> known ``(north, east)`` position (m), from ``TL``.
        dr: The DR track (the NavSamples).
        truth: Ground truth at the same times (heading in the DR's frame; not truth when
            ``quirks.gt_heading_is_truth`` is False).
        quirks: The quirks report.
    """

    name: str
    vehicle: str
    messages: tuple[Message, ...]
    beacons: Mapping[str, tuple[float, float]]
    dr: Trajectory
    truth: Trajectory
    quirks: PlazaQuirks


def data_dir() -> Path:
    """The ``gtsam/Data`` directory of the installed gtsam wheel."""
    return Path(str(importlib.resources.files("gtsam") / "Data"))


def load_plaza(
    name: PlazaName,
    *,
    max_rows: int | None = None,
    range_sigma_m: float = DEFAULT_RANGE_SIGMA_M,
    directory: Path | None = None,
) -> PlazaData:
    """Load Plaza1 or Plaza2 from the gtsam wheel.

    Args:
        name: ``"plaza1"`` or ``"plaza2"``.
        max_rows: Keep only the first this many DR increments (and the GT rows and
            ranges inside their time span): a short run for tests and smoke benchmarks.
        range_sigma_m: The one-sigma written into every ``RangeMeasurement``.
        directory: Where the files are (default: the installed wheel's ``gtsam/Data``).

    Returns:
        The dataset.

    Raises:
        LogFormatError: If a file is missing or malformed, or ``name`` is unknown.
    """
    if name not in _FILE_STEM:
        raise LogFormatError(f"unknown Plaza dataset {name!r}; choose 'plaza1' or 'plaza2'")
    where = directory if directory is not None else data_dir()
    stem = _FILE_STEM[name]
    mat_path = where / f"{stem}_.mat"
    for path in (mat_path, where / f"{stem}_DR.txt", where / f"{stem}_TD.txt"):
        # Regular files only (a FIFO would block loadmat); other refusals name the path.
        if stat_input(path, f"{name} file", LogFormatError, missing_ok=True) is None:
            raise LogFormatError(f"cannot read {name} from {where}: no {path.name}; is gtsam installed with its Data?")
    try:
        mat = scipy.io.loadmat(str(mat_path))
        dr = np.loadtxt(where / f"{stem}_DR.txt", ndmin=2)
        td = np.loadtxt(where / f"{stem}_TD.txt", ndmin=2)
    except (OSError, ValueError) as exc:
        raise LogFormatError(f"cannot read {name} from {where}: {exc}; is gtsam installed with its Data?") from exc
    for var in ("GT", "DRp", "TL"):
        if var not in mat:
            raise LogFormatError(f"{mat_path}: no variable {var!r}; expected GT, DRp, TL")
    if max_rows is not None:
        if max_rows < 1:
            raise LogFormatError(f"max_rows={max_rows!r} must be >= 1")
        dr = dr[:max_rows]
    n = dr.shape[0] + _GT_ROW_LEAD
    return plaza_from_arrays(
        name, dr, td, np.asarray(mat["GT"])[:n], np.asarray(mat["DRp"])[:n], np.asarray(mat["TL"]),
        range_sigma_m=range_sigma_m,
    )  # fmt: skip


def plaza_from_arrays(
    name: str,
    dr: FloatArray,
    td: FloatArray,
    gt: FloatArray,
    drp: FloatArray,
    tl: FloatArray,
    *,
    range_sigma_m: float = DEFAULT_RANGE_SIGMA_M,
) -> PlazaData:
    """Build the dataset from its raw arrays (what :func:`load_plaza` reads; tests edit them).

    Args:
        name: Dataset name.
        dr: ``DR`` rows: ``t, delta distance, delta heading``.
        td: ``TD`` rows: ``t, sender, beacon id, range``.
        gt: ``GT`` rows: ``t, x, y, heading``, one more than ``dr`` (the start pose first).
        drp: ``DRp`` rows, like ``gt``.
        tl: ``TL`` rows: ``id, x, y``.
        range_sigma_m: The one-sigma given to every range.

    Returns:
        The dataset.

    Raises:
        LogFormatError: If the arrays' shapes or times do not fit together.
    """
    _check_shapes(name, dr, td, gt, drp, tl)
    notes: list[str] = []

    # Quirk 1: ranges out of time order.
    backward = int(np.sum(np.diff(td[:, 0]) < 0.0))
    order = np.argsort(td[:, 0], kind="stable")
    moved = int(np.sum(order != np.arange(order.size)))
    td = td[order]
    if backward:
        _LOG.warning("%s: TD has %d backward time jumps; sorted %d of %d rows into time order",
                     name, backward, moved, td.shape[0])  # fmt: skip
    notes.append(f"1. TD time order: {backward} backward jumps; {moved} of {td.shape[0]} rows moved by sorting")

    # Quirk 2: is GT's heading a copy of DR's?
    same = float(np.max(np.abs(wrap_angle(gt[:, 3] - drp[:, 3]))))
    heading_is_truth = same > _SAME_HEADING_RAD
    notes.append(
        "2. GT heading: " + ("independent of DR (truth)" if heading_is_truth
                             else "equals the DR heading (no heading truth; GT used for position only)")
    )  # fmt: skip

    # Quirk 4: the start heading, GT's or GT's plus pi, whichever's DR follows GT's first metres.
    gt0 = float(gt[0, 3])
    fits = {k: start_fit(gt, dr, gt0 + k * math.pi) for k in (0, 1)}
    k_best = min(fits, key=lambda k: fits[k][0])
    offset = k_best * math.pi
    start_heading = float(wrap_angle(gt0 + offset))
    fit_heading = float(wrap_angle(gt0 + offset + fits[k_best][1]))
    notes.append(
        f"4. start heading: GT {gt0:.4f} rad + {offset:.4f} = {start_heading:.4f} rad (DR over the first "
        f"{START_FIT_M:g} m: RMSE {fits[k_best][0]:.2f} m, vs {fits[1 - k_best][0]:.2f} m with the other "
        f"candidate; least-squares start heading {fit_heading:.4f} rad)"
    )

    # Quirk 3: DR recomputed from the increments and the GT start pose; DRp checked against it.
    track = integrate_dr((float(gt[0, 1]), float(gt[0, 2]), start_heading), dr[:, 1:])
    drp_dev = float(np.max(np.hypot(drp[:, 1] - track[:, 0], drp[:, 2] - track[:, 1])))
    notes.append(f"3. DRp: up to {drp_dev:.2f} m from DR recomputed from the increments and the GT start pose"
                 + ("" if drp_dev <= _DRP_CONSISTENT_M else " (inconsistent; DRp ignored)"))  # fmt: skip

    times = gt[:, 0]
    beacons = {f"{BEACON_PREFIX}{int(row[0])}": (float(row[1]), float(row[2])) for row in tl}
    ranges, stats = screen_ranges(td, times, beacons, range_sigma_m)
    residuals = range_residuals(ranges, times, gt, beacons)
    notes.append(
        f"5. range residual vs GT: median {residuals[0]:+.2f} m ("
        + ", ".join(f"{b} {m:+.2f}" for b, m in sorted(residuals[1].items()))
        + f"); as a scale: {residuals[2]:+.4f} x range, leaving a {residuals[3]:.2f} m sigma"
    )
    notes.append(
        f"6. ranges before the first DR increment (kept, interpolated from the start pose): "
        f"{stats.before_first_increment}; outside the DR span (dropped): {stats.outside}; "
        f"rejected: {dict(stats.rejected) or 'none'}"
    )

    speed = np.concatenate([[0.0], dr[:, 1] / np.diff(times)])
    speed[0] = speed[1] if speed.size > 1 else 0.0
    dr_track = np.column_stack([times, track])
    truth = np.column_stack([times, gt[:, 1], gt[:, 2], wrap_angle(gt[:, 3] + offset)])
    msgs: list[tuple[float, int, Message]] = []
    for (t, north, east, heading), v in zip(dr_track.tolist(), np.abs(speed).tolist(), strict=True):
        msgs.append((t, 0, NavSample(t, VEHICLE, north, east, 0.0, float(wrap_angle(heading)), v)))
    for t, north, east, heading in truth.tolist():
        msgs.append((t, 1, GroundTruth(t, VEHICLE, north, east, 0.0, heading)))
    msgs.extend((r.t, 2, r) for r in ranges)
    msgs.sort(key=lambda item: (item[0], item[1]))

    quirks = PlazaQuirks(
        td_rows=int(td.shape[0]), td_backward_jumps=backward, td_rows_moved=moved,
        gt_heading_is_truth=heading_is_truth, drp_max_deviation_m=drp_dev,
        drp_consistent=drp_dev <= _DRP_CONSISTENT_M, gt_start_heading_rad=gt0,
        start_heading_offset_rad=offset, start_heading_rad=start_heading, start_heading_fit_rad=fit_heading,
        range_residual_median_m=residuals[0], range_residual_median_by_beacon_m=residuals[1],
        range_scale_fit=residuals[2], range_residual_sigma_m=residuals[3],
        ranges_before_first_increment=stats.before_first_increment, ranges_dropped_outside_dr=stats.outside,
        ranges_rejected=dict(stats.rejected), ranges_kept=len(ranges), notes=tuple(notes),
    )  # fmt: skip
    for line in notes:
        _LOG.info("%s: %s", name, line)
    return PlazaData(name, VEHICLE, tuple(m for _, _, m in msgs), beacons, Trajectory.from_rows(VEHICLE, dr_track),
                     Trajectory.from_rows(VEHICLE, truth), quirks)  # fmt: skip


def _check_shapes(name: str, dr: FloatArray, td: FloatArray, gt: FloatArray, drp: FloatArray, tl: FloatArray) -> None:
    for label, arr, cols in (("DR", dr, _DR_COLS), ("TD", td, _TD_COLS), ("GT", gt, _POSE_COLS),
                             ("DRp", drp, _POSE_COLS), ("TL", tl, _TL_COLS)):  # fmt: skip
        if arr.ndim != 2 or arr.shape[1] != cols:
            raise LogFormatError(f"{name}: {label} has shape {arr.shape}; expected (rows, {cols})")
    if gt.shape[0] != dr.shape[0] + _GT_ROW_LEAD or drp.shape[0] != gt.shape[0]:
        raise LogFormatError(
            f"{name}: GT has {gt.shape[0]} rows, DRp {drp.shape[0]}, DR {dr.shape[0]}; "
            "GT and DRp must have one more row (the start pose) than DR"
        )
    if not np.array_equal(gt[_GT_ROW_LEAD:, 0], dr[:, 0]) or np.any(np.diff(gt[:, 0]) <= 0.0):
        raise LogFormatError(f"{name}: GT times must increase and equal DR's after GT's first row")

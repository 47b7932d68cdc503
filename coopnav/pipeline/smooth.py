"""Offline smoothing of a whole mission log: every record through one estimator, then the results.

Ranges between the two vehicles see their relative position only: a common
translation or rotation of both tracks is invisible to them (the gauge). So
the results live in the FV's DR frame, as onboard: the correction ``c(t)``
(added to the LV's DR position, Eq. 24) with its covariance at every range
used, and the LV's track in that frame, ``LV DR + c``. The FV's own DR is the
frame. Where the log has ground truth, the true correction at the same times
is ``(LV true - LV DR) - (FV true - FV DR)`` and each estimate is scored
against it.

The batch factor graph's estimates are smoothed (every range informs every
time); the EKF's, the closed form's and the incremental graphs' are what the
FV had onboard at each range's time (filtered), which is the honest number
for those estimators.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from coopnav.errors import CoopnavError
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.protocol import Pair
from coopnav.estimators.registry import make_estimator
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import GroundTruth, Message, NavSample, RelativeEstimate

Progress = Callable[[int], None]


@dataclass(frozen=True, slots=True)
class SmoothResult:
    """What smoothing one log with one estimator gives.

    Attributes:
        estimator: The estimator's name.
        pair: The two vehicles.
        estimates: The correction at every range used (time order).
        lv_track: ``(t, north, east)`` rows at every FV DR sample: the LV in the FV's
            DR frame (``LV DR + c``).
        fv_track: ``(t, north, east)`` rows: the FV's DR at the same times.
        truth: The true correction at the estimates' times (``(n, 2)``), or ``None`` without ground truth.
        true_relative: The true LV-minus-FV position at the tracks' times (``(m, 2)``), or ``None``.
        ranges_used: Ranges the estimator used.
        wall_s: Time spent (s).
    """

    estimator: str
    pair: Pair
    estimates: tuple[RelativeEstimate, ...]
    lv_track: FloatArray
    fv_track: FloatArray
    truth: FloatArray | None
    true_relative: FloatArray | None
    ranges_used: int
    wall_s: float

    @property
    def errors_m(self) -> FloatArray | None:
        """Distance between estimated and true correction at each time (``None`` without truth)."""
        if self.truth is None:
            return None
        est = np.array([(e.offset_north, e.offset_east) for e in self.estimates]).reshape(-1, 2)
        return np.asarray(np.hypot(*(est - self.truth).T))

    def summary(self) -> dict[str, float | int | str]:
        """Counts, time and, with truth, the error's RMSE, median, maximum and final value (m).

        The ``track_`` figures score the LV's track in the FV's frame at every FV DR
        sample against the true relative position (between ranges too).
        """
        out: dict[str, float | int | str] = {"estimator": self.estimator, "ranges_used": self.ranges_used,
                                             "estimates": len(self.estimates), "wall_s": self.wall_s}  # fmt: skip
        errors = self.errors_m
        if errors is not None and errors.size:
            out |= {"rmse_m": float(np.sqrt(np.mean(errors**2))), "median_m": float(np.median(errors)),
                    "max_m": float(errors.max()), "final_m": float(errors[-1])}  # fmt: skip
        if self.true_relative is not None and len(self.true_relative):
            track = np.hypot(*((self.lv_track[:, 1:] - self.fv_track[:, 1:]) - self.true_relative).T)
            out |= {"track_rmse_m": float(np.sqrt(np.mean(track**2))), "track_max_m": float(track.max())}
        return out


Tracks = dict[str, DrTrack]


def _pair_tracks(records: Sequence[Message], pair: Pair) -> tuple[Tracks | None, Tracks | None]:
    """Both vehicles' ground truth and DR, in one pass (``None`` where either vehicle has none)."""
    truth = {name: DrTrack(name) for name in (pair.lv, pair.fv)}
    dr = {name: DrTrack(name) for name in (pair.lv, pair.fv)}
    for r in records:
        if isinstance(r, GroundTruth) and r.vehicle in truth:
            truth[r.vehicle].add(DrPose(r.t, r.north, r.east, r.heading, 0.0, r.depth))
        elif isinstance(r, NavSample) and r.vehicle in dr:
            dr[r.vehicle].add(DrPose.of(r))
    complete = [tracks if all(len(t) for t in tracks.values()) else None for tracks in (truth, dr)]
    return complete[0], complete[1]


def _relative_at(times: FloatArray, truth: Tracks | None, pair: Pair) -> FloatArray | None:
    if truth is None:
        return None
    rows = [((lv := truth[pair.lv].at(t)).north - (fv := truth[pair.fv].at(t)).north, lv.east - fv.east) for t in times]
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


def _correction_at(times: FloatArray, truth: Tracks | None, dr: Tracks | None, pair: Pair) -> FloatArray | None:
    if truth is None or dr is None:
        return None
    rows = []
    for t in times:
        (lt, ft), (ld, fd) = (truth[pair.lv].at(t), truth[pair.fv].at(t)), (dr[pair.lv].at(t), dr[pair.fv].at(t))
        rows.append(((lt.north - ld.north) - (ft.north - fd.north), (lt.east - ld.east) - (ft.east - fd.east)))
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


def true_relative(times: FloatArray, records: Sequence[Message], pair: Pair) -> FloatArray | None:
    """The true LV-minus-FV position at ``times`` (``(n, 2)``), or ``None`` without ground truth."""
    return _relative_at(times, _pair_tracks(records, pair)[0], pair)


def true_correction(times: FloatArray, records: Sequence[Message], pair: Pair) -> FloatArray | None:
    """The true correction at ``times`` from the log's ground truth and both vehicles' DR.

    Args:
        times: Times (s).
        records: The log.
        pair: The two vehicles.

    Returns:
        ``(n, 2)`` corrections (north, east), or ``None`` if the log lacks truth or
        either vehicle's DR.
    """
    return _correction_at(times, *_pair_tracks(records, pair), pair)


def _tracks(
    inputs: RelativeInputs, times: FloatArray, estimates: Sequence[RelativeEstimate], *, smoothed: bool
) -> tuple[FloatArray, FloatArray]:
    """Both tracks at every FV DR sample: the FV's DR, and the LV's DR plus the correction then.

    A smoothed correction is interpolated between the ranges' times; a filtered one
    is held from each range to the next (what the FV had), zero before the first.
    """
    grid = np.array([p.t for p in inputs.fv.poses if p.t <= times[-1]])
    c = np.array([(e.offset_north, e.offset_east) for e in estimates])
    if smoothed:
        cn, ce = np.interp(grid, times, c[:, 0]), np.interp(grid, times, c[:, 1])
    else:
        i = np.searchsorted(times, grid, side="right") - 1
        cn, ce = (np.where(i >= 0, c[np.maximum(i, 0), k], 0.0) for k in (0, 1))
    lv = [inputs.lv.at(float(t)) for t in grid]
    fv = [inputs.fv.at(float(t)) for t in grid]
    lv_track = np.array([(t, p.north + n, p.east + e) for t, p, n, e in zip(grid, lv, cn, ce, strict=True)])
    fv_track = np.array([(t, p.north, p.east) for t, p in zip(grid, fv, strict=True)])
    return lv_track.reshape(-1, 3), fv_track.reshape(-1, 3)


def smooth(records: Sequence[Message], estimator: str, pair: Pair, progress: Progress | None = None) -> SmoothResult:
    """Run one estimator over a whole log.

    Args:
        records: The log's records, in time order.
        estimator: An estimator name (:func:`coopnav.estimators.registry.names`).
        pair: The two vehicles.
        progress: Called with the number of records done, every few thousand.

    Returns:
        The result.

    Raises:
        CoopnavError: If the log has no usable range between the pair.
    """
    started = time.perf_counter()
    est = make_estimator(estimator, pair)
    # The pipeline's own view of the pair's tracks and ranges: when each range becomes
    # usable (the FV's DR reaches its time) is when a filtered estimate is asked for it.
    view = RelativeInputs(pair)
    filtered: list[RelativeEstimate] = []
    times: list[float] = []
    step = max(1, len(records) // 100)
    for i, rec in enumerate(records):
        est.add(rec)
        view.add(rec)
        ready = view.take_ready() if view.pending else []
        if ready and (not times or ready[-1].t > times[-1]):
            times.append(ready[-1].t)
            if not est.smoothed:  # a smoothed estimate is a whole solve: ask once, at the end
                filtered.append(est.estimate(ready[-1].t))
        if progress is not None and (i + 1) % step == 0:
            progress(i + 1)
    if not times:
        raise CoopnavError(
            f"no usable range between {pair.fv!r} and {pair.lv!r} in the log; check the vehicle names (--fv, --lv)"
        )
    est.finalize()
    # Smoothed: every range informs every time, so every estimate is asked after the last range.
    estimates = [est.estimate(t) for t in times] if est.smoothed else filtered
    t_arr = np.array(times)
    lv_track, fv_track = _tracks(view, t_arr, estimates, smoothed=est.smoothed)
    truth, dr = _pair_tracks(records, pair)
    return SmoothResult(estimator, pair, tuple(estimates), lv_track, fv_track,
                        _correction_at(t_arr, truth, dr, pair), _relative_at(lv_track[:, 0], truth, pair),
                        est.ranges_used, time.perf_counter() - started)  # fmt: skip

"""The per-estimator files ``coopnav smooth`` writes: the corrections and tracks as CSV rows, and the bag.

CSV times are the log's own stamps (``t``, s, as in the log, so rows join with it)
and seconds from the log's start (``t_rel_s``, what a reader plots). The bag is
one of (``--bag``):

* ``compact`` (the default): the two tracks only (``NavSample`` of the LV in the
  FV's frame and of the FV's DR), at most one sample per ``1 / --bag-rate``
  seconds (default 1 Hz) and the last one, so it covers the whole log: small
  enough to keep beside every run;
* ``full``: the tracks at every FV DR sample and the estimates at their times;
* ``none``: no bag.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from coopnav.cli.smooth import BagMode
from coopnav.frames import FloatArray
from coopnav.io.bags import BagWriter
from coopnav.messages import NavSample
from coopnav.pipeline.replay import LogResult
from coopnav.trajectory import Trajectory

BAG_NAME = "smoothed.bag"


def correction_rows(r: LogResult, t0: float) -> list[dict[str, object]]:
    """``corrections.csv``: the correction at every range used, its covariance, status and, with truth, error.

    Args:
        r: One estimator's result.
        t0: The log's start (s), for ``t_rel_s``.

    Returns:
        The rows.
    """
    scored = r.correction
    rows: list[dict[str, object]] = []
    k = 0  # index into the scored estimates (those the truth covers)
    for i, e in enumerate(r.estimates):
        nn, ne, _, ee = e.covariance
        row: dict[str, object] = {"t": e.t, "t_rel_s": e.t - t0, "offset_north_m": e.offset_north,
                                  "offset_east_m": e.offset_east, "cov_nn": nn, "cov_ne": ne, "cov_ee": ee,
                                  "status": e.status}  # fmt: skip
        if scored is not None:
            # Every row has the truth columns (a CSV has one header); empty where truth does not cover it.
            inside = bool(scored.scored[i])
            row |= {"true_north_m": scored.truth[k, 0] if inside else "",
                    "true_east_m": scored.truth[k, 1] if inside else "",
                    "error_m": scored.errors[k] if inside else ""}  # fmt: skip
            k += inside
        rows.append(row)
    return rows


def trajectory_columns(r: LogResult, t0: float) -> dict[str, FloatArray]:
    """``trajectories.csv``: both tracks at every FV DR sample, with the LV's covariance in the FV's frame.

    Args:
        r: One estimator's result.
        t0: The log's start (s), for ``t_rel_s``.

    Returns:
        The columns (:func:`track_columns`).
    """
    return track_columns(r.lv_track, r.fv_track, t0)


def track_columns(lv: Trajectory, fv: Trajectory, t0: float) -> dict[str, FloatArray]:
    """Two tracks on one time grid as columns, with the LV's covariance (the fleet's pair tracks too).

    Args:
        lv: The LV's track in the FV's frame (its covariance, that of its position relative to
            the FV; NaN without one).
        fv: The FV's track at the same times.
        t0: The log's start (s), for ``t_rel_s``.

    Returns:
        ``t, t_rel_s, lv_north_m, lv_east_m, fv_north_m, fv_east_m, cov_nn, cov_ne, cov_ee``
        (:func:`~coopnav.io.tables.format_csv_columns`).
    """
    cov = lv.covariance if lv.covariance is not None else np.full((len(lv), 2, 2), math.nan)
    return {"t": lv.t, "t_rel_s": lv.t - t0, "lv_north_m": lv.north, "lv_east_m": lv.east, "fv_north_m": fv.north,
            "fv_east_m": fv.east, "cov_nn": cov[:, 0, 0], "cov_ne": cov[:, 0, 1], "cov_ee": cov[:, 1, 1]}  # fmt: skip


def compact_indices(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """The samples a compact bag keeps: the first in each ``1 / rate_hz`` s from the first, and the last.

    Args:
        t: ``(n,)`` increasing times (s), at least one.
        rate_hz: The rate (Hz, > 0).

    Returns:
        The kept indices, increasing.
    """
    bins = np.floor((t - t[0]) * rate_hz)
    first = np.flatnonzero(np.r_[True, np.diff(bins) > 0])
    return np.union1d(first, [t.size - 1])


def _nav(track: Trajectory, i: int) -> NavSample:
    speed = 0.0  # positions only: the smoother gives no velocity
    return NavSample(float(track.t[i]), track.vehicle, float(track.north[i]), float(track.east[i]), 0.0,
                     float(track.heading[i]), speed)  # fmt: skip


def write_bag(path: Path, r: LogResult, source: Path, mode: BagMode, rate_hz: float) -> None:
    """Write one estimator's bag (see the module docstring); nothing for ``mode="none"``.

    Args:
        path: The bag to write.
        r: The estimator's result.
        source: The log smoothed (named in the bag's metadata).
        mode: ``none``, ``compact`` or ``full``.
        rate_hz: The compact bag's rate (Hz).
    """
    if mode == "none":
        return
    lv, fv = r.lv_track, r.fv_track
    meta: dict[str, object] = {"generator": "coopnav smooth", "source": str(source), "estimator": r.estimator,
                               "frame": f"the DR frame of {r.pair.fv!r}", "bag": mode}  # fmt: skip
    keep = compact_indices(lv.t, rate_hz) if mode == "compact" else np.arange(len(lv))
    if mode == "compact":
        meta["rate_hz"] = rate_hz
    estimates = iter(r.estimates if mode == "full" else ())
    pending = next(estimates, None)
    with BagWriter(path, meta) as bag:
        for i in keep:
            while pending is not None and pending.t <= lv.t[i]:
                bag.write(pending)
                pending = next(estimates, None)
            bag.write(_nav(lv, int(i)))
            bag.write(_nav(fv, int(i)))
        for e in [pending, *estimates]:
            if e is not None:
                bag.write(e)

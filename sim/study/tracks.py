"""Tracks of one study run, for the thesis's Figs. 54-56.

``run_tracks`` strings one run's TP start and end positions into polylines;
``following_tracks`` is ``generateComparisonTracks``: after the procedure the
LV drives on, and the FV tries to stay a fixed distance behind it using the
LV's reports, with and without the correction (DR errors keep accumulating).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopnav.frames import FloatArray, unit_vector
from sim.study.config import StudyConfig
from sim.study.model import Round


@dataclass(frozen=True, slots=True)
class RunTracks:
    """Polylines ``(P, 2)`` of one run's correction procedure.

    Attributes:
        lv_intended: The LV's intended (reported) track from the origin.
        lv_true: The LV's true track.
        fv_intended: The FV's intended (DR) track.
        fv_true: The FV's true track.
        lv_true_at_range: LV true positions when each range was taken ``(K, 2)``.
        fv_true_at_range: FV true positions when each range was taken ``(K, 2)``.
    """

    lv_intended: FloatArray
    lv_true: FloatArray
    fv_intended: FloatArray
    fv_true: FloatArray
    lv_true_at_range: FloatArray
    fv_true_at_range: FloatArray


def _polyline(origin: FloatArray, starts: FloatArray, ends: FloatArray) -> FloatArray:
    legs = np.stack([starts, ends], axis=1).reshape(-1, 2)
    return np.vstack([origin[None, :], legs])


def run_tracks(cfg: StudyConfig, rnd: Round, run: int = 0) -> RunTracks:
    """The tracks of run ``run`` of a round.

    Args:
        cfg: The setting.
        rnd: The round.
        run: Index of the run.

    Returns:
        The polylines.
    """
    zero = np.zeros(2)
    forced = np.asarray(cfg.forced_error_m, dtype=np.float64)
    return RunTracks(
        lv_intended=_polyline(zero, rnd.lv_intended_start[run], rnd.lv_intended_end[run]),
        lv_true=_polyline(forced, rnd.lv_true_start[run], rnd.lv_true_end[run]),
        fv_intended=_polyline(zero, rnd.fv_intended_start[run], rnd.fv_intended_end[run]),
        fv_true=_polyline(zero, rnd.fv_true_start[run], rnd.fv_true_end[run]),
        lv_true_at_range=rnd.lv_true_end[run],
        fv_true_at_range=rnd.fv_true_end[run],
    )


@dataclass(frozen=True, slots=True)
class FollowingTracks:
    """Two-point segments ``(2, 2)`` of the track following after a correction.

    Attributes:
        lv_intended: The LV's intended track.
        lv_true: The LV's true track.
        fv_true_uncorrected: The FV's true track following the raw LV reports.
        fv_true_corrected: The FV's true track following the corrected reports.
    """

    lv_intended: FloatArray
    lv_true: FloatArray
    fv_true_uncorrected: FloatArray
    fv_true_corrected: FloatArray


def following_tracks(
    cfg: StudyConfig,
    rnd: Round,
    lv_bias_rad: float,
    fv_bias_rad: float,
    run: int = 0,
    follow_m: float = 100.0,
    travel_m: float = 500.0,
) -> FollowingTracks:
    """``generateComparisonTracks``: follow ``follow_m`` behind the LV for ``travel_m``.

    Args:
        cfg: The setting.
        rnd: The round that produced the correction.
        lv_bias_rad: The run's LV compass bias.
        fv_bias_rad: The run's FV compass bias.
        run: Index of the run.
        follow_m: Intended distance behind the LV (the MATLAB's 100 m).
        travel_m: Distance driven after the procedure (the MATLAB's 500 m).

    Returns:
        The segments.
    """
    h = cfg.heading_rad
    lv_i, lv_t = rnd.lv_intended_end[run, -1], rnd.lv_true_end[run, -1]
    fv_error = rnd.fv_true_end[run, -1] - rnd.fv_intended_end[run, -1]
    behind = follow_m * unit_vector(h)

    def segment(start: FloatArray, course: float) -> FloatArray:
        return np.array([start, start + travel_m * unit_vector(course)])

    return FollowingTracks(
        lv_intended=segment(lv_i, h),
        lv_true=segment(lv_t, h + lv_bias_rad),
        fv_true_uncorrected=segment(lv_i - behind + fv_error, h + fv_bias_rad),
        fv_true_corrected=segment(lv_i + rnd.correction[run] - behind + fv_error, h + fv_bias_rad),
    )

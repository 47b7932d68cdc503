"""The thesis's MATLAB correction study (Appendix B), vectorised over runs.

Literal to ``calculateLVTrack``, ``calculateFVTrack``, ``calculateRanges`` and
``analyzeCorrectionFactor``, with one observation that makes it vectorisable:
in the MATLAB both vehicles start at (0, 0) and every true leg is the intended
leg rotated by the vehicle's compass bias (the LV's track is along heading +
bias, each FV leg is rotated by its bias), so a true position is exactly the
intended position rotated by the bias about the start, plus the LV's forced
error. ``tests/sim/test_study_model.py`` checks this against a leg-by-leg port.

Depth: a TP's ``down`` is the FV's depth below the LV there, so ranges are
slant ranges and the solvers project them with that known depth difference
(the MATLAB put both vehicles at the TP depth but subtracted it in Eq. 25; with
the default zero depths the two agree).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from coopnav.correction import solve_multi_point, solve_two_point
from coopnav.frames import BoolArray, FloatArray, rotate, unit_vector
from coopnav.models import slant_range
from sim.modem import spurious_error
from sim.study.config import StudyConfig

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Round:
    """One correction round for ``R`` runs: tracks, ranges and the analysis.

    Positions have shape ``(R, K, 2)`` (one per TP) unless noted.

    Attributes:
        lv_intended_start: LV intended (reported) position at each TP start.
        lv_intended_end: LV intended position when each range is taken.
        lv_true_start: LV true position at each TP start.
        lv_true_end: LV true position when each range is taken.
        fv_intended_start: FV intended (DR) position at each TP start.
        fv_intended_end: FV intended position when each range is taken.
        fv_true_start: FV true position at each TP start.
        fv_true_end: FV true position when each range is taken.
        ranges_m: Measured ranges ``(R, K)``, spurious errors included.
        range_errors_m: The spurious errors added ``(R, K)``.
        correction: The correction factor ``(R, 2)``.
        consistent: Whether the ranges admitted an exact fit ``(R,)``.
        pre_error_m: Relative error before the correction at the last TP ``(R,)``.
        residual: Relative error after the correction, ``(R, 2)``.
        residual_m: Its magnitude ``(R,)``.
        relative_error: Relative error vector before the correction ``(R, 2)``.
    """

    lv_intended_start: FloatArray
    lv_intended_end: FloatArray
    lv_true_start: FloatArray
    lv_true_end: FloatArray
    fv_intended_start: FloatArray
    fv_intended_end: FloatArray
    fv_true_start: FloatArray
    fv_true_end: FloatArray
    ranges_m: FloatArray
    range_errors_m: FloatArray
    correction: FloatArray
    consistent: BoolArray
    pre_error_m: FloatArray
    residual: FloatArray
    residual_m: FloatArray
    relative_error: FloatArray

    @property
    def improvement_m(self) -> FloatArray:
        """Reduction of the relative error by the correction (m)."""
        return self.pre_error_m - self.residual_m

    @property
    def percent_reduction(self) -> FloatArray:
        """Reduction as a percentage of the pre-correction error (0 where that was 0)."""
        pre = np.where(self.pre_error_m > 0.0, self.pre_error_m, 1.0)
        return np.where(self.pre_error_m > 0.0, 100.0 * self.improvement_m / pre, 0.0)


def lv_track(
    cfg: StudyConfig, dr_time_s: float, lv_bias: FloatArray, forced: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``calculateLVTrack``: the LV's intended and true positions at each TP.

    Args:
        cfg: The study setting.
        dr_time_s: DR time before the first TP.
        lv_bias: LV compass biases (rad), ``(R,)``.
        forced: The LV's initial true offset, ``(R, 2)``.

    Returns:
        Intended start, intended end, true start and true end, each ``(R, K, 2)``.
    """
    legs = np.concatenate([[dr_time_s], cfg.transit_times_s()])
    # Time along track at each TP start: DR time, then per TP the delay and a transit.
    start_t = np.cumsum(legs) + cfg.delay_s * np.arange(len(legs))
    end_t = start_t + cfg.delay_s
    along = unit_vector(cfg.heading_rad)
    int_start = np.broadcast_to(cfg.speed_mps * start_t[:, None] * along, (len(lv_bias), len(legs), 2))
    int_end = np.broadcast_to(cfg.speed_mps * end_t[:, None] * along, int_start.shape)
    true_start = forced[:, None, :] + rotate(int_start, lv_bias[:, None])
    true_end = forced[:, None, :] + rotate(int_end, lv_bias[:, None])
    return np.asarray(int_start), np.asarray(int_end), true_start, true_end


def fv_track(
    cfg: StudyConfig,
    lv_int_start: FloatArray,
    lv_int_end: FloatArray,
    fv_bias: FloatArray,
    offset: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``calculateFVTrack``: the FV flies to each placed TP and tracks the LV during the delay.

    Args:
        cfg: The study setting.
        lv_int_start: LV intended position at each TP start, ``(R, K, 2)``.
        lv_int_end: LV intended position at each TP end.
        fv_bias: FV compass biases (rad), ``(R,)``.
        offset: Correction the FV adds to the LV's reports, ``(R, 2)``.

    Returns:
        Intended start, intended end, true start and true end, each ``(R, K, 2)``.
    """
    placed = rotate(cfg.test_points.horizontal, cfg.heading_rad)
    int_start = lv_int_start + offset[:, None, :] + placed
    int_end = lv_int_end + offset[:, None, :] + placed
    return (
        int_start,
        int_end,
        rotate(int_start, fv_bias[:, None]),
        rotate(int_end, fv_bias[:, None]),
    )


def measure_ranges(
    cfg: StudyConfig, lv_true: FloatArray, fv_true: FloatArray, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """``calculateRanges``: true ranges plus spurious errors.

    With probability ``p_spurious`` a range gets an error uniform in
    ``[0, max_spurious_m)`` with a random sign. Three uniforms are drawn per range
    whatever the outcome, so the stream does not depend on the geometry. A
    negative result (an error larger than the range) is clamped to zero and
    counted in a warning.

    Args:
        cfg: The study setting.
        lv_true: LV true positions at the ranging times, ``(R, K, 2)``.
        fv_true: FV true positions, ``(R, K, 2)``.
        rng: The study's generator.

    Returns:
        Measured ranges and the spurious errors, each ``(R, K)``.
    """
    true = slant_range(fv_true, lv_true, cfg.test_points.depths).range_m
    u = rng.random((3, *true.shape))
    errors = spurious_error(u[0], u[1], u[2], cfg.p_spurious, cfg.max_spurious_m)
    measured = true + errors
    negative = int(np.count_nonzero(measured < 0.0))
    if negative:
        _LOG.warning("%d spurious ranges fell below zero and were clamped to 0 m", negative)
    return np.maximum(measured, 0.0), errors


def solve(cfg: StudyConfig, rel_tps: FloatArray, ranges: FloatArray, prior: FloatArray) -> tuple[FloatArray, BoolArray]:
    """The correction from TP positions relative to the LV and the ranges.

    Args:
        cfg: The study setting (its TP count picks two-point or multi-point).
        rel_tps: TP positions relative to the LV (Eq. 14), ``(R, K, 2)``.
        ranges: Measured ranges ``(R, K)``.
        prior: The FV's expected correction ``(R, 2)``.

    Returns:
        Corrections ``(R, 2)`` and whether each fit was exact/converged ``(R,)``.
    """
    dz = cfg.test_points.depths
    if rel_tps.shape[1] == 2:
        two = solve_two_point(rel_tps[:, 0], rel_tps[:, 1], ranges[:, 0], ranges[:, 1], dz[0], dz[1], prior)
        return two.correction, two.intersects
    multi = solve_multi_point(rel_tps, ranges, dz)
    return multi.correction, multi.converged


def run_round(
    cfg: StudyConfig,
    lv_bias: FloatArray,
    fv_bias: FloatArray,
    rng: np.random.Generator,
    *,
    dr_time_s: float,
    forced: FloatArray,
    offset: FloatArray,
) -> Round:
    """One correction procedure for every run, and ``analyzeCorrectionFactor``.

    Args:
        cfg: The study setting.
        lv_bias: LV compass biases (rad), ``(R,)``.
        fv_bias: FV compass biases (rad), ``(R,)``.
        rng: The study's generator.
        dr_time_s: DR time before the first TP.
        forced: LV initial true offset ``(R, 2)``.
        offset: The correction the FV already applies to LV reports ``(R, 2)``.

    Returns:
        The round.
    """
    lv_is, lv_ie, lv_ts, lv_te = lv_track(cfg, dr_time_s, lv_bias, forced)
    fv_is, fv_ie, fv_ts, fv_te = fv_track(cfg, lv_is, lv_ie, fv_bias, offset)
    ranges, errors = measure_ranges(cfg, lv_te, fv_te, rng)
    rel_tps = fv_ie - lv_ie  # Eq. 14 from the two DR estimates
    correction, consistent = solve(cfg, rel_tps, ranges, offset)
    true_rel = lv_te[:, -1] - fv_te[:, -1]
    believed_rel = lv_ie[:, -1] - fv_ie[:, -1]
    rel_error = true_rel - believed_rel
    residual = true_rel - (believed_rel + correction)
    return Round(
        lv_is, lv_ie, lv_ts, lv_te, fv_is, fv_ie, fv_ts, fv_te, ranges, errors, correction, consistent,
        np.hypot(rel_error[:, 0], rel_error[:, 1]), residual, np.hypot(residual[:, 0], residual[:, 1]),
        rel_error,
    )  # fmt: skip


def run_rounds(cfg: StudyConfig, lv_bias: FloatArray, fv_bias: FloatArray, rng: np.random.Generator) -> list[Round]:
    """``executeTwoPointCorrection``: the first correction and the repeated ones.

    Each repeated round restarts both vehicles at the origin, dead-reckons for
    one transit time (as the MATLAB does) and lets the FV offset its TPs by the
    previous correction; the LV's forced error follows ``cfg.repeat_model``.

    Args:
        cfg: The study setting.
        lv_bias: LV compass biases (rad), ``(R,)``.
        fv_bias: FV compass biases (rad), ``(R,)``.
        rng: The study's generator.

    Returns:
        One round per correction.
    """
    n = len(lv_bias)
    forced = np.broadcast_to(np.asarray(cfg.forced_error_m, dtype=np.float64), (n, 2))
    rounds = [
        run_round(
            cfg,
            lv_bias,
            fv_bias,
            rng,
            dr_time_s=cfg.dr_time_s,
            forced=forced,
            offset=np.zeros((n, 2)),
        )
    ]
    repeat_dr_time = float(cfg.transit_times_s()[0])
    for _ in range(1, cfg.corrections):
        prev = rounds[-1]
        carried = -prev.residual if cfg.repeat_model == "matlab" else prev.relative_error
        rounds.append(
            run_round(
                cfg,
                lv_bias,
                fv_bias,
                rng,
                dr_time_s=repeat_dr_time,
                forced=carried,
                offset=prev.correction,
            )
        )
    return rounds

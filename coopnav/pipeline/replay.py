"""Replaying a whole mission log: every record through one estimator (filter or smoother), then the results.

Ranges between the two vehicles see their relative position only: a common
translation or rotation of both tracks is invisible to them (the gauge). So
the results live in the FV's DR frame, as onboard: the correction ``c(t)``
(added to the LV's DR position, Eq. 24) with its covariance at every range
used, and the LV's track in that frame, ``LV DR + c``. The FV's own DR is the
frame. Where the log has ground truth, the true correction at the same times
is ``(LV true - LV DR) - (FV true - FV DR)`` and each estimate is scored
against it, and the LV's track against the true relative position
(:mod:`coopnav.eval`: only where the truth covers the time).

The batch factor graph's estimates are smoothed (every range informs every
time); the EKF's, the closed form's and the incremental graphs' are what the
FV had onboard at each range's time (filtered), which is the honest number
for those estimators.

An estimate no range constrained (``status="prior"``: zero, the prior's
covariance) is no correction. A result counts its corrections; one with none is
a no-op and says so: a warning with the estimator's reason
(:func:`coopnav.estimators.protocol.idle_reason`), and a summary with
``corrections: 0`` and that ``reason`` instead of error statistics, since those
would be dead reckoning's error scored as the estimator's.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coopnav.errors import CoopnavError
from coopnav.estimators import registry
from coopnav.estimators.graph.calibrate import Calibration, with_calibrate
from coopnav.estimators.graph.config import Calibrate
from coopnav.estimators.graph.pair import calibration_of
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.protocol import Pair, idle_reason
from coopnav.estimators.registry import make_estimator
from coopnav.eval import Score, Truth, score
from coopnav.messages import Message, RelativeEstimate
from coopnav.models.drift import DriftPrior
from coopnav.pipeline.tracks import replay_tracks
from coopnav.trajectory import Trajectory

_LOG = logging.getLogger(__name__)
Progress = Callable[[int], None]


@dataclass(frozen=True, slots=True)
class LogResult:
    """What replaying one log through one estimator gives.

    Attributes:
        estimator: The estimator's name.
        pair: The two vehicles.
        estimates: The correction at every range used (time order).
        lv_track: The LV in the FV's DR frame (``LV DR + c``) at every FV DR sample of the
            log, propagated with DR after the last range (heading: the LV's DR heading; ``c`` is
            a translation); its covariance is the correction's (:mod:`coopnav.pipeline.tracks`).
        fv_track: The FV's DR at the same times.
        correction: The estimates against the true correction, where the log's truth and
            DR cover their times (``None`` without either vehicle's truth or DR).
        relative: ``lv_track - fv_track`` against the true LV-minus-FV position, where
            both truths cover the time (``None`` without either vehicle's truth).
        ranges_used: Ranges the estimator used.
        wall_s: Time spent (s).
        config: The estimator's config as it ran (its registered config class, resolved;
            calibrated, if it was).
        corrections: Estimates a range constrained (status other than ``"prior"``).
        reason: Why there is no correction, when there is none (else ``None``).
        calibration: The noise models calibrated from the log (``None``: not calibrated).
    """

    estimator: str
    pair: Pair
    estimates: tuple[RelativeEstimate, ...]
    lv_track: Trajectory
    fv_track: Trajectory
    correction: Score | None
    relative: Score | None
    ranges_used: int
    wall_s: float
    config: Any
    corrections: int
    reason: str | None = None
    calibration: Calibration | None = None

    def summary(self) -> dict[str, float | int | str]:
        """Counts, time and, with truth, the correction error's RMSE, median, maximum and final value (m).

        The ``track_`` figures score the LV's track in the FV's frame at every FV DR
        sample against the true relative position (between ranges too). Samples the
        truth does not cover are left out; their counts appear (``unscored_estimates``,
        ``unscored_track``) only when there are any. Without a correction there are no
        statistics but a ``reason``: the estimates are the prior's zero, so their errors
        would be dead reckoning's.
        """
        out: dict[str, float | int | str] = {"estimator": self.estimator, "ranges_used": self.ranges_used,
                                             "estimates": len(self.estimates), "corrections": self.corrections,
                                             "wall_s": self.wall_s}  # fmt: skip
        if not self.corrections:
            return out | {"reason": self.reason or "no correction"}
        for key, prefix, names, got in (("unscored_estimates", "", _CORRECTION_STATS, self.correction),
                                        ("unscored_track", "track_", _TRACK_STATS, self.relative)):  # fmt: skip
            if got is not None and got.stats is not None:
                out |= got.stats.as_dict(prefix, names)
            if got is not None and got.unscored:
                out[key] = got.unscored
        return out


#: The statistics the summary gives (the result files' and the demo table's columns).
_CORRECTION_STATS = ("rmse", "median", "max", "final")
_TRACK_STATS = ("rmse", "max")


def replay_log(
    records: Sequence[Message], estimator: str, pair: Pair, config: Any = None, progress: Progress | None = None,
    calibrate: Calibrate | None = None,
) -> LogResult:  # fmt: skip
    """Run one estimator over a whole log, as the FV would have (filters) or after it (smoothers).

    Args:
        records: The log's records, in time order.
        estimator: An estimator name (:func:`coopnav.estimators.registry.names`).
        pair: The two vehicles.
        config: The estimator's settings (its registered config class; default: the registry's).
        progress: Called with the number of records done, every few thousand.
        calibrate: Overrides a graph config's ``calibrate``. With ``"auto"`` a batch graph
            calibrates its noise models on the log at its end
            (:meth:`~coopnav.estimators.graph.pair.PairGraph.calibrate`) and gives its
            estimates under them; other estimators ignore it.

    Returns:
        The result.

    Raises:
        CoopnavError: If the log has no usable range between the pair, or the config is
            not the estimator's.
    """
    started = time.perf_counter()
    resolved = with_calibrate(registry.spec(estimator).resolve(pair, config), calibrate)
    est = make_estimator(estimator, pair, resolved)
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
        raise CoopnavError(_no_range(view))
    est.finalize()  # a batch graph asked to calibrate does it here
    calibration = calibration_of(est)
    if calibration is not None:
        resolved = calibration.config
    # Smoothed: every range informs every time, so every estimate is asked after the last range.
    estimates = [est.estimate(t) for t in times] if est.smoothed else filtered
    t_arr = np.array(times)
    prior = getattr(resolved, "prior", None)
    lv_track, fv_track = replay_tracks(view, estimates, prior if isinstance(prior, DriftPrior) else DriftPrior(),
                                       smoothed=est.smoothed)  # fmt: skip
    truth = Truth.from_records(records)
    offsets = np.array([(e.offset_north, e.offset_east) for e in estimates])
    corrections = sum(e.status != "prior" for e in estimates)
    reason = None if corrections else idle_reason(est)
    if reason is not None:
        _LOG.warning("%s made no correction in %d estimates: %s", estimator, len(estimates), reason)
    return LogResult(estimator, pair, tuple(estimates), lv_track, fv_track,
                     score(t_arr, offsets, truth.correction(pair.lv, pair.fv, t_arr)),
                     score(lv_track.t, lv_track.positions - fv_track.positions,
                           truth.relative(pair.lv, pair.fv, lv_track.t)),
                     est.ranges_used, time.perf_counter() - started, resolved, corrections, reason,
                     calibration)  # fmt: skip


def _no_range(view: RelativeInputs) -> str:
    """Why no range between the pair was usable, naming what the log holds."""
    pair = view.pair
    head = f"no usable range between {pair.fv!r} and {pair.lv!r} in the log"
    if not view.ranges:
        return f"{head}; check the vehicle names (--fv, --lv)"
    first = min(r.t for r in view.ranges)
    for name, track in ((pair.fv, view.fv), (pair.lv, view.lv)):
        if len(track) == 0:
            return f"{head}: {len(view.ranges)} ranges between them, but no DR of {name!r}; map its DR topic"
    return (
        f"{head}: {len(view.ranges)} ranges between them from t={first:.3f} s, but the DR of {pair.fv!r} ends at "
        f"t={view.fv.last_t:.3f} s; a range is used once the FV's DR reaches its time: give the FV's whole DR"
    )

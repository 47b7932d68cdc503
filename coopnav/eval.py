"""Scoring estimates against ground truth: one truth per log, one set of statistics, three variants.

Every score in coopnav (the log pipelines, the CLI, the benchmarks) comes from
here, so one number means one thing everywhere:

* :class:`Truth` holds each vehicle's ground-truth track and DR track, read
  from a log's :class:`~coopnav.messages.GroundTruth` and
  :class:`~coopnav.messages.NavSample` records in one pass.
* :class:`ErrorStats` is the one fixed set of statistics of an error series,
  evo's APE set plus the final error: RMSE, mean, median, standard deviation
  (population), min, max, final, and the count. An empty series has no
  statistics (:func:`error_stats` gives ``None``), never NaNs.
* A sample is scored only where truth exists: inside the time span of every
  track its reference needs. Truth is never held past its ends; the samples
  outside are left out and counted (:attr:`Score.unscored`).

The variants: a vehicle's position, raw (:meth:`Truth.position`) or after the
one SE(2) transform of all the estimates that best fits the truth
(:func:`score_aligned`, the gauge ranges cannot see); and a pair's relative
quantities, the LV-minus-FV position (:meth:`Truth.relative`) and the
correction ``(LV true - LV DR) - (FV true - FV DR)`` the relative estimators
estimate (:meth:`Truth.correction`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from coopnav.align import Se2, fit_se2
from coopnav.consistency import nees
from coopnav.errors import TrajectoryError
from coopnav.frames import ArrayLike, BoolArray, FloatArray
from coopnav.messages import GroundTruth, Message, NavSample
from coopnav.trajectory import Trajectory

# nees lives with the other consistency numbers (coopnav.consistency); it is exported here too
# because callers score with it beside the error statistics.
__all__ = ["ErrorStats", "Reference", "Score", "Truth", "distances", "error_stats", "nees", "score",
           "score_aligned", "score_position"]  # fmt: skip

#: Coordinates per point: (north, east).
_DIMS = 2
#: Fewer scored points cannot fix the alignment's rotation.
_MIN_ALIGN_POINTS = 2


@dataclass(frozen=True, slots=True)
class ErrorStats:
    """The statistics of one series of error lengths (m), in time order.

    Attributes:
        rmse: Root mean square.
        mean: Mean.
        median: Median.
        std: Standard deviation (population, ``ddof=0``, as evo's).
        min: Smallest.
        max: Largest.
        final: The last one (where a run ended up).
        n: How many.
    """

    #: The statistics' names, in the order :meth:`as_dict` gives them.
    NAMES: ClassVar[tuple[str, ...]] = ("rmse", "mean", "median", "std", "min", "max", "final")

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    final: float
    n: int

    @classmethod
    def of(cls, errors: ArrayLike) -> ErrorStats:
        """The statistics of a non-empty series.

        Args:
            errors: Error lengths (m), 1-D, in time order.

        Returns:
            The statistics.

        Raises:
            TrajectoryError: If the series is empty or not 1-D.
        """
        e = np.asarray(errors, dtype=np.float64)
        if e.ndim != 1 or not e.size:
            raise TrajectoryError(f"errors have shape {e.shape}; give a non-empty 1-D series (error_stats allows none)")
        return cls(float(np.sqrt(np.mean(e**2))), float(np.mean(e)), float(np.median(e)), float(np.std(e)),
                   float(e.min()), float(e.max()), float(e[-1]), int(e.size))  # fmt: skip

    def as_dict(self, prefix: str = "", names: Iterable[str] = NAMES) -> dict[str, float]:
        """The statistics as result-file fields: ``{prefix}{name}_m``.

        Args:
            prefix: Put before each name (e.g. ``"track_"``).
            names: Which statistics (default all, in :attr:`NAMES` order).

        Returns:
            Field -> value (m).
        """
        return {f"{prefix}{name}_m": float(getattr(self, name)) for name in names}


def error_stats(errors: ArrayLike) -> ErrorStats | None:
    """The statistics of a series, or ``None`` for an empty one (no statistic of nothing).

    Args:
        errors: Error lengths (m), 1-D, in time order.

    Returns:
        The statistics, or ``None``.
    """
    return ErrorStats.of(errors) if np.size(errors) else None


def distances(estimate: ArrayLike, truth: ArrayLike) -> FloatArray:
    """Lengths of the errors between ``(n, 2)`` estimated and true points (north, east).

    Args:
        estimate: Estimated points.
        truth: True points.

    Returns:
        ``(n,)`` error lengths (m).

    Raises:
        TrajectoryError: If the shapes differ.
    """
    a, b = np.asarray(estimate, dtype=np.float64), np.asarray(truth, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != _DIMS:
        raise TrajectoryError(f"estimate {a.shape} and truth {b.shape} must both be (n, 2); pair each point")
    d = a - b
    return np.asarray(np.hypot(d[:, 0], d[:, 1]))


@dataclass(frozen=True, slots=True)
class Reference:
    """The truth at some asked times: where it exists, and its value there.

    Attributes:
        inside: Per asked time, whether every track the reference needs covers it.
        values: ``(k, 2)`` the true value at the times inside (north, east).
    """

    inside: BoolArray
    values: FloatArray


@dataclass(frozen=True, slots=True)
class Score:
    """An estimate series scored against a reference, where the reference exists.

    Attributes:
        t: ``(k,)`` the times scored.
        truth: ``(k, 2)`` the reference there.
        errors: ``(k,)`` the error lengths there (m).
        scored: ``(n,)`` per sample asked, whether it was scored.
        stats: The errors' statistics (``None`` when nothing was scored).
    """

    t: FloatArray
    truth: FloatArray
    errors: FloatArray
    scored: BoolArray
    stats: ErrorStats | None

    @property
    def unscored(self) -> int:
        """Samples left out because the truth did not cover their time."""
        return int(self.scored.size - np.count_nonzero(self.scored))


def score(times: ArrayLike, estimate: ArrayLike, reference: Reference | None) -> Score | None:
    """Score ``(n, 2)`` estimates at ``times`` against a reference, only where it exists.

    Args:
        times: ``(n,)`` the estimates' times (s).
        estimate: ``(n, 2)`` the estimates (north, east).
        reference: The reference at the same times (:class:`Truth`'s), or ``None``.

    Returns:
        The score, or ``None`` without a reference.

    Raises:
        TrajectoryError: If the estimates and the reference do not match in length.
    """
    if reference is None:
        return None
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    est = np.asarray(estimate, dtype=np.float64).reshape(-1, 2)
    if est.shape[0] != t.size or reference.inside.size != t.size:
        raise TrajectoryError(f"{t.size} times, {est.shape[0]} estimates, {reference.inside.size} reference flags; "
                              "give one of each per sample")  # fmt: skip
    errors = distances(est[reference.inside], reference.values)
    return Score(t[reference.inside], reference.values, errors, reference.inside, error_stats(errors))


def _reference(times: ArrayLike, tracks: Iterable[Trajectory | None]) -> tuple[FloatArray, BoolArray] | None:
    """The times, and where every one of ``tracks`` covers them (``None`` if a track is missing)."""
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    inside = np.ones(t.shape, dtype=np.bool_)
    for track in tracks:
        if track is None or not len(track):
            return None
        inside &= track.covers(t)
    return t, inside


#: Vehicle -> time -> (north, east, heading): a dict per vehicle, so a repeated time keeps the later row.
_Rows = dict[str, dict[float, tuple[float, float, float]]]


def _tracks(rows: _Rows) -> dict[str, Trajectory]:
    return {v: Trajectory.from_rows(v, [(t, *x[t]) for t in sorted(x)]) for v, x in rows.items()}


@dataclass(frozen=True, slots=True)
class Truth:
    """A log's ground truth and DR, per vehicle, to score estimates against.

    Attributes:
        truth: Vehicle -> its ground-truth track.
        dr: Vehicle -> its DR track.
    """

    truth: Mapping[str, Trajectory]
    dr: Mapping[str, Trajectory]

    @classmethod
    def from_records(cls, records: Iterable[Message]) -> Truth:
        """Read every vehicle's ground truth and DR from a log, in one pass.

        A repeated time keeps the later record, as :class:`~coopnav.estimators.track.DrTrack`
        does; records out of time order are sorted.

        Args:
            records: The log's records.

        Returns:
            The truth (vehicles without records are absent).
        """
        true_rows: _Rows = {}
        dr_rows: _Rows = {}
        for r in records:
            if isinstance(r, GroundTruth | NavSample):
                rows = dr_rows if isinstance(r, NavSample) else true_rows
                rows.setdefault(r.vehicle, {})[r.t] = (r.north, r.east, r.heading)
        return cls(_tracks(true_rows), _tracks(dr_rows))

    def position(self, vehicle: str, times: ArrayLike) -> Reference | None:
        """A vehicle's true position at ``times``, where its truth covers them.

        Args:
            vehicle: The vehicle.
            times: Times (s).

        Returns:
            The reference, or ``None`` without the vehicle's truth.
        """
        got = _reference(times, [self.truth.get(vehicle)])
        if got is None:
            return None
        t, inside = got
        return Reference(inside, self.truth[vehicle].at(t[inside]).positions)

    def relative(self, lv: str, fv: str, times: ArrayLike) -> Reference | None:
        """The true LV-minus-FV position at ``times``, where both truths cover them.

        Args:
            lv: The leader.
            fv: The follower.
            times: Times (s).

        Returns:
            The reference, or ``None`` without either vehicle's truth.
        """
        got = _reference(times, [self.truth.get(lv), self.truth.get(fv)])
        if got is None:
            return None
        t, inside = got
        at = t[inside]
        return Reference(inside, self.truth[lv].at(at).positions - self.truth[fv].at(at).positions)

    def correction(self, lv: str, fv: str, times: ArrayLike) -> Reference | None:
        """The true correction ``(LV true - LV DR) - (FV true - FV DR)`` at ``times`` (Eq. 24's ``c``).

        Only where both truths and both DR tracks cover the time: DR is not
        extrapolated either, so every scored value is measured, not modelled.

        Args:
            lv: The leader.
            fv: The follower.
            times: Times (s).

        Returns:
            The reference, or ``None`` without either vehicle's truth or DR.
        """
        got = _reference(times, [self.truth.get(lv), self.truth.get(fv), self.dr.get(lv), self.dr.get(fv)])
        if got is None:
            return None
        t, inside = got
        at = t[inside]
        lv_err = self.truth[lv].at(at).positions - self.dr[lv].at(at).positions
        fv_err = self.truth[fv].at(at).positions - self.dr[fv].at(at).positions
        return Reference(inside, lv_err - fv_err)


def score_position(track: Trajectory, truth: Truth) -> Score | None:
    """A vehicle's track against its truth at the track's times, unaligned.

    Args:
        track: The track (any vehicle's: its ``vehicle`` names the truth).
        truth: The truth.

    Returns:
        The score, or ``None`` without that vehicle's truth.
    """
    return score(track.t, track.positions, truth.position(track.vehicle, track.t))


def score_aligned(tracks: Mapping[str, Trajectory], truth: Truth) -> tuple[dict[str, Score], Se2 | None]:
    """Every track against its truth after the one SE(2) transform of all of them that fits the truth best.

    The fit (:func:`coopnav.align.fit_se2`) uses every scored sample of every
    vehicle at once, so it removes only what the whole set shares (the gauge).

    Args:
        tracks: Vehicle -> its track.
        truth: The truth.

    Returns:
        ``(scores, alignment)``: the aligned scores of the vehicles with truth, and the
        transform; empty and ``None`` with fewer than two scored samples in all.
    """
    refs = {v: ref for v, tr in tracks.items() if (ref := truth.position(v, tr.t)) is not None}
    est = {v: tracks[v].positions[ref.inside] for v, ref in refs.items()}
    if sum(len(p) for p in est.values()) < _MIN_ALIGN_POINTS:
        return {}, None
    fit = fit_se2(np.vstack(list(est.values())), np.vstack([ref.values for ref in refs.values()]))
    scores = {}
    for v, ref in refs.items():
        aligned = fit.apply(tracks[v].positions)
        got = score(tracks[v].t, aligned, ref)
        if got is not None:
            scores[v] = got
    return scores, fit

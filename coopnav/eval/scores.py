"""Scores of estimates against a reference, only where it exists: raw, SE(2)-aligned."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from coopnav.align import Se2, fit_se2
from coopnav.errors import TrajectoryError
from coopnav.eval.stats import ErrorStats, distances, error_stats
from coopnav.eval.truth import Reference, Truth
from coopnav.frames import ArrayLike, BoolArray, FloatArray
from coopnav.trajectory import Trajectory

#: Fewer scored points cannot fix the alignment's rotation.
_MIN_ALIGN_POINTS = 2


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

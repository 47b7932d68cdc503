"""Pair-relative tracks from a smoothed fleet graph: every ranged pair, as the pair view gives one pair.

For the link ``a~b`` (names sorted, :func:`~coopnav.estimators.graph.factors.link_name`)
the first vehicle's DR is the frame and the second is the other vehicle, as
``coopnav smooth LOG --fv a --lv b`` would have them: at each DR sample of ``a``,
``b``'s track in ``a``'s DR frame is ``a``'s DR plus ``b - a`` from the fleet's
smoothed tracks (:meth:`~coopnav.estimators.graph.FleetGraph.trajectory`, so the
pair file's ``b - a`` is ``tracks/b - tracks/a`` at those times). Its covariance is
the pair view's: the correction's (``e_b - e_a``, each ``e`` a vehicle's smoothed
position minus its DR, so that of ``b``'s position relative to ``a``) from the
fleet graph's joint marginal of the two keyframes at every range between them
(:meth:`~coopnav.estimators.graph.FleetGraph.correction`), interpolated between
ranges and grown by the drift prior after the last
(:func:`~coopnav.pipeline.tracks.replay_tracks`, the pair view's own tracks).

The cost is one joint marginal per range of each pair asked and one pass over the
frame vehicle's DR samples: linear in the ranges and samples of the pairs asked.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from coopnav.estimators.graph import FleetGraph
from coopnav.estimators.graph.factors import link_name
from coopnav.estimators.inputs import RelativeInputs
from coopnav.estimators.protocol import Pair
from coopnav.eval import Score, Truth, score
from coopnav.messages import Message, RangeMeasurement, RelativeEstimate
from coopnav.pipeline.tracks import replay_tracks
from coopnav.trajectory import Trajectory

#: What the pair tracks are, in words, for result files.
PAIR_FRAME = (
    "per link 'a~b' (names sorted): b's track in a's DR frame at every DR sample of a, with the covariance of "
    "b's position relative to a from the fleet graph's joint marginals, as 'coopnav smooth LOG --fv a --lv b' "
    "gives its trajectories.csv (lv = b, fv = a)"
)


@dataclass(frozen=True, slots=True)
class PairTrack:
    """One ranged pair's relative track.

    Attributes:
        link: ``"a~b"``, names sorted.
        pair: ``fv = a`` (its DR is the frame), ``lv = b``.
        estimates: The correction ``e_b - e_a`` at every range between them (time order).
        lv_track: ``b`` in ``a``'s DR frame at each DR sample of ``a`` (``a``'s DR plus the
            smoothed ``b - a``), with the covariance of its position relative to ``a``.
        fv_track: ``a``'s DR at the same times.
        relative: ``lv_track - fv_track`` against the true ``b - a``, where both truths cover
            the time (``None`` without either vehicle's truth).
    """

    link: str
    pair: Pair
    estimates: tuple[RelativeEstimate, ...]
    lv_track: Trajectory
    fv_track: Trajectory
    relative: Score | None

    def summary(self) -> dict[str, float | int | str]:
        """The link, its two roles, the ranges used and, with truth, the relative track's RMSE and maximum (m)."""
        out: dict[str, float | int | str] = {"link": self.link, "fv": self.pair.fv, "lv": self.pair.lv,
                                             "estimates": len(self.estimates)}  # fmt: skip
        got = self.relative
        if got is not None and got.stats is not None:
            out |= got.stats.as_dict("track_", ("rmse", "max"))
        if got is not None and got.unscored:
            out["unscored_track"] = got.unscored
        return out


def ranged_pairs(records: Sequence[Message], vehicles: Collection[str]) -> dict[str, tuple[float, ...]]:
    """Every pair of ``vehicles`` with ranges between them, and those ranges' times.

    Args:
        records: The log's records.
        vehicles: The vehicles with tracks (beacons and others are left out).

    Returns:
        Link -> the ranges' distinct times, increasing; links sorted.
    """
    times: dict[str, set[float]] = {}
    for r in records:
        if isinstance(r, RangeMeasurement) and r.src in vehicles and r.dst in vehicles and r.src != r.dst:
            times.setdefault(link_name(r.src, r.dst), set()).add(r.t)
    return {link: tuple(sorted(ts)) for link, ts in sorted(times.items())}


def pair_track(
    graph: FleetGraph, link: str, times: Sequence[float], truth: Truth, tracks: Mapping[str, Trajectory]
) -> PairTrack:
    """One pair's relative track from a solved fleet graph (see the module docstring).

    Args:
        graph: The solved graph (batch: its answer is smoothed).
        link: ``"a~b"``: both vehicles have keyframes in it.
        times: The ranges' times between them (at least one).
        truth: The log's truth, for the score.
        tracks: Vehicle -> its smoothed track at its DR samples (the fleet's, reused where its
            times are the frame vehicle's).

    Returns:
        The track.
    """
    fv, lv = link.split("~")
    pair = Pair(fv=fv, lv=lv)
    estimates = tuple(graph.correction(pair, t) for t in times)
    view = RelativeInputs(pair, graph.tracks)
    held, fv_track = replay_tracks(view, estimates, graph.config.prior, smoothed=True)
    # b - a from the smoothed tracks (the correction between ranges is the graph's, not interpolated).
    grid = fv_track.t

    def smoothed(vehicle: str) -> Trajectory:
        known = tracks.get(vehicle)
        same = known is not None and known.t.shape == grid.shape and bool(np.all(known.t == grid))
        return known if known is not None and same else graph.trajectory(vehicle, grid)

    between = smoothed(lv).positions - smoothed(fv).positions
    lv_track = dataclasses.replace(held, north=fv_track.north + between[:, 0], east=fv_track.east + between[:, 1])
    relative = score(lv_track.t, lv_track.positions - fv_track.positions, truth.relative(lv, fv, lv_track.t))
    return PairTrack(link, pair, estimates, lv_track, fv_track, relative)


def pair_tracks(
    graph: FleetGraph, records: Sequence[Message], truth: Truth, tracks: Mapping[str, Trajectory]
) -> dict[str, PairTrack]:
    """Every ranged pair's relative track (vehicles with keyframes only).

    Args:
        graph: The solved graph.
        records: The log's records (for the ranges' times).
        truth: The log's truth.
        tracks: Vehicle -> its smoothed track at its DR samples.

    Returns:
        Link -> its track, links sorted.
    """
    ranged = [v for v in graph.vehicles if graph.has_keyframes(v)]
    pairs = ranged_pairs(records, ranged)
    return {link: pair_track(graph, link, times, truth, tracks) for link, times in pairs.items()}


def pair_summaries(pairs: Mapping[str, PairTrack]) -> list[dict[str, float | int | str]]:
    """Every pair's :meth:`PairTrack.summary`, in link order."""
    return [pairs[link].summary() for link in sorted(pairs)]

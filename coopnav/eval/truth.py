"""One truth per log: each vehicle's true and DR tracks, and the references scored against them."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from coopnav.frames import ArrayLike, BoolArray, FloatArray
from coopnav.messages import GroundTruth, Message, NavSample
from coopnav.trajectory import Trajectory


@dataclass(frozen=True, slots=True)
class Reference:
    """The truth at some asked times: where it exists, and its value there.

    Attributes:
        inside: Per asked time, whether every track the reference needs covers it.
        values: ``(k, 2)`` the true value at the times inside (north, east).
    """

    inside: BoolArray
    values: FloatArray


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

"""Keeping clear of every vehicle a follower hears of, not only of its leader.

In a formation the followers of one leader fly side by side, and a follower's
carrot says nothing of where the others are. Each follower that is told of
another's plan (that vehicle's status reports, in their common leader's DR
frame: :func:`~coopnav.planner.convoy.in_leader_frame`) predicts it along that
plan like the leader (:func:`~coopnav.planner.lv_belief.predict_report`), moves
it into its own frame with its correction of the leader's, and keeps the same
rules as for the leader: no commanded point within ``d_min + margin`` of it
(:func:`~coopnav.planner.safety.safe_waypoint`), and no closing on one ahead
faster than the gap allows (:func:`~coopnav.planner.safety.gap_limited_speed`).

Pure functions; points are ``(north, east)`` metres.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from coopnav.errors import MessageError
from coopnav.messages import Point2, RelativeEstimate, StatusReport
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.lv_belief import corrected_point, predict_report
from coopnav.planner.safety import gap_limited_speed, safe_waypoint

__all__ = ["Heard", "Neighbour", "clear_of", "neighbours_now"]

#: A vehicle counts as ahead within 60 degrees of the FV's way to its waypoint: one abeam,
#: as in a formation, is flown past, not closed on (slowing for it would let one astern close).
_AHEAD_COS = 0.5


@dataclass(frozen=True, slots=True)
class Neighbour:
    """Another vehicle as the follower predicts it now, in its own DR frame.

    Attributes:
        vehicle: Its name.
        position: Where it is predicted (m).
        speed: Its predicted speed (m/s).
    """

    vehicle: str
    position: Point2
    speed: float


def neighbours_now(
    reports: Iterable[StatusReport], t: float, correction: RelativeEstimate | None
) -> tuple[Neighbour, ...]:
    """Every vehicle heard of, predicted to ``t`` along its reported plan and corrected into the FV's frame.

    Args:
        reports: The latest report of each (in the leader's DR frame).
        t: Now (s; a report sent later than ``t`` is taken as it is).
        correction: The FV's correction of the leader's frame, or ``None``.

    Returns:
        One :class:`Neighbour` per report.
    """
    out = []
    for report in reports:
        now = predict_report(report, max(t, report.t_sent))
        out.append(Neighbour(report.vehicle, corrected_point((now.north, now.east), correction), now.speed))
    return tuple(out)


class Heard:
    """The newest report of each vehicle a follower hears of, and where they are now.

    Its own followers (a convoy) tell it their plans in their leader's frame, which is
    its own; every other vehicle tells it in its leader's frame.
    """

    def __init__(self, name: str, leader: str, followers: Sequence[str] = ()) -> None:
        """Hear nothing yet.

        Args:
            name: The follower's name.
            leader: Its leader's name.
            followers: Its own followers.
        """
        self._own = (name, leader)
        self._followers = tuple(followers)
        self._latest: dict[str, StatusReport] = {}

    def keep(self, reports: Sequence[StatusReport]) -> None:
        """Keep the newest report of each (reports can overtake each other in the channel).

        Raises:
            MessageError: If a report is the follower's own or its leader's (none is then kept).
        """
        wrong = next((r.vehicle for r in reports if r.vehicle in self._own), None)
        if wrong is not None:
            raise MessageError(f"heard report of {wrong!r}: pass this FV's leader's reports as report=, not heard=")
        for r in reports:
            last = self._latest.get(r.vehicle)
            if last is None or r.t_sent >= last.t_sent:
                self._latest[r.vehicle] = r

    def now(self, t: float, correction: RelativeEstimate | None) -> tuple[Neighbour, ...]:
        """Every vehicle heard of at ``t``, in the follower's frame (``correction``: of its leader's)."""
        beside = [r for r in self._latest.values() if r.vehicle not in self._followers]
        astern = [r for r in self._latest.values() if r.vehicle in self._followers]
        return neighbours_now(beside, t, correction) + neighbours_now(astern, t, None)


def clear_of(
    cfg: FtlConfig, waypoint: Point2, speed: float, own: Point2, neighbours: Sequence[Neighbour]
) -> tuple[Point2, float, bool]:
    """A command kept clear of every neighbour: its waypoint pushed out of their clearance, its speed capped.

    Each neighbour in turn moves the waypoint out of its ``d_min + margin``
    (:func:`~coopnav.planner.safety.safe_waypoint`); one ahead caps the speed so the
    FV closes on it no nearer than that clearance (``gap_limited_speed`` with
    ``d_offset = d_min``).

    Args:
        cfg: Planner settings.
        waypoint: The command's waypoint (already clear of the leader, m).
        speed: Its speed (m/s).
        own: The FV's position (m).
        neighbours: The vehicles heard of (:func:`neighbours_now`).

    Returns:
        The waypoint, the speed, and whether either was changed.
    """
    point, capped, changed = (float(waypoint[0]), float(waypoint[1])), speed, False
    for n in neighbours:
        # No turning away from a neighbour inside its d_min: one abeam is flown past, and
        # one of its own followers, astern, slows for it (turning away from several at once
        # only trades one clearance for another).
        point, moved = safe_waypoint(cfg, point, own, n.position, leave=False)
        to_wp = (point[0] - own[0], point[1] - own[1])
        to_n = (n.position[0] - own[0], n.position[1] - own[1])
        norm = math.hypot(*to_wp) * math.hypot(*to_n)
        ahead = norm > 0.0 and (to_wp[0] * to_n[0] + to_wp[1] * to_n[1]) >= _AHEAD_COS * norm
        slower = gap_limited_speed(cfg, capped, own, n.position, n.speed, cfg.d_min_m) if ahead else capped
        changed = changed or moved or slower != capped
        capped = slower
    return point, capped, changed

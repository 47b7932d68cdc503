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

Where a follower puts a neighbour is the neighbour's DR less its correction of the
leader's frame, plus the follower's own: wrong by the difference of the two
corrections' errors, which nothing but those corrections bounds (no range is taken
between followers). While the corrections are priors (the leader's track not yet
placed) the two followers' DR drift apart unseen, and a clearance kept from the
neighbour as estimated is no clearance at all. So the clearance of a neighbour is
widened by the relative estimate's uncertainty as the carrot's offset is by the
leader's (:func:`~coopnav.planner.carrot.uncertainty_allowance` along the line
between them), and of two followers within it the one astern gives way. The
neighbour's covariance is not reported: a follower of the same leader estimating
the same frame is taken to be as uncertain as the follower itself, its error
independent (twice the follower's covariance).

Pure functions; points are ``(north, east)`` metres.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from coopnav.errors import MessageError
from coopnav.messages import Point2, RelativeEstimate, StatusReport
from coopnav.planner.carrot import uncertainty_allowance
from coopnav.planner.ftl_config import FtlConfig
from coopnav.planner.lv_belief import corrected_point, predict_report
from coopnav.planner.safety import gap_limited_speed, safe_waypoint

__all__ = ["Heard", "Neighbour", "clear_of", "neighbour_allowance", "neighbours_now", "relative_covariance"]

#: A vehicle counts as ahead within 60 degrees of the FV's way to its waypoint: one abeam,
#: as in a formation, is flown past, not closed on (slowing for it would let one astern close).
_AHEAD_COS = 0.5
#: Within a neighbour's widened clearance one of the two must give way: the one with the
#: other anywhere ahead of its beam. Flying one course, as a formation's followers do, each
#: puts the other wrong by the same difference of corrections with the opposite sign, so
#: exactly one of them finds the other ahead.
_GIVE_WAY_COS = 0.0
#: The neighbour's error is taken as large as the follower's own and independent of it.
_BOTH_ERRORS = 2.0
_NO_COVARIANCE = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class Neighbour:
    """Another vehicle as the follower predicts it now, in its own DR frame.

    Attributes:
        vehicle: Its name.
        position: Where it is predicted (m).
        speed: Its predicted speed (m/s).
        covariance: Row-major 2x2 covariance of ``position`` relative to the FV (m^2; zero:
            known exactly, as a follower's own followers are taken, whose reports are in its frame).
    """

    vehicle: str
    position: Point2
    speed: float
    covariance: tuple[float, float, float, float] = _NO_COVARIANCE


def neighbours_now(
    reports: Iterable[StatusReport], t: float, correction: RelativeEstimate | None
) -> tuple[Neighbour, ...]:
    """Every vehicle heard of, predicted to ``t`` along its reported plan and corrected into the FV's frame.

    Args:
        reports: The latest report of each (in the leader's DR frame).
        t: Now (s; a report sent later than ``t`` is taken as it is).
        correction: The FV's correction of the leader's frame, or ``None``.

    Returns:
        One :class:`Neighbour` per report, its covariance twice the correction's (see the module docstring).
    """
    covariance = _NO_COVARIANCE if correction is None else relative_covariance(correction)
    out = []
    for report in reports:
        now = predict_report(report, max(t, report.t_sent))
        position = corrected_point((now.north, now.east), correction)
        out.append(Neighbour(report.vehicle, position, now.speed, covariance))
    return tuple(out)


def relative_covariance(correction: RelativeEstimate) -> tuple[float, float, float, float]:
    """The covariance of a neighbour relative to the FV: its correction's and the FV's, taken equal and independent."""
    nn, ne, en, ee = correction.covariance
    return (_BOTH_ERRORS * nn, _BOTH_ERRORS * ne, _BOTH_ERRORS * en, _BOTH_ERRORS * ee)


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
    FV closes on it no nearer than that clearance widened by the uncertainty of its
    position along the line between the two (``gap_limited_speed`` with ``d_offset =
    d_min`` plus :func:`neighbour_allowance`). Ahead is within 60 degrees of the FV's
    way to its waypoint, or, once inside the clearance, anywhere forward of its beam:
    of two followers side by side and too near for what they know of each other, the
    one astern drops back.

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
        # only trades one clearance for another). Nor pushing the waypoint out of the widened
        # clearance: pushed away from where the neighbour is only believed to be, it goes
        # across the formation toward the others.
        point, moved = safe_waypoint(cfg, point, own, n.position, leave=False)
        allowance = neighbour_allowance(cfg, own, n)
        wide = dataclasses.replace(cfg, safety_margin_m=cfg.safety_margin_m + allowance) if allowance > 0.0 else cfg
        to_wp = (point[0] - own[0], point[1] - own[1])
        to_n = (n.position[0] - own[0], n.position[1] - own[1])
        distance = math.hypot(*to_n)
        norm = math.hypot(*to_wp) * distance
        least = _GIVE_WAY_COS if distance < wide.clearance_m else _AHEAD_COS
        ahead = norm > 0.0 and (to_wp[0] * to_n[0] + to_wp[1] * to_n[1]) >= least * norm
        slower = gap_limited_speed(wide, capped, own, n.position, n.speed, cfg.d_min_m) if ahead else capped
        changed = changed or moved or slower != capped
        capped = slower
    return point, capped, changed


def neighbour_allowance(cfg: FtlConfig, own: Point2, neighbour: Neighbour) -> float:
    """What the uncertainty of a neighbour's position adds to its clearance (m, >= 0).

    The carrot's allowance for the leader (:func:`~coopnav.planner.carrot.uncertainty_allowance`,
    ``cfg.offset_rule``) of the neighbour's covariance, along the line from it to the FV
    (an exactly known neighbour, or one on the FV itself, adds nothing along no line).
    """
    dn, de = own[0] - neighbour.position[0], own[1] - neighbour.position[1]
    distance = math.hypot(dn, de)
    if neighbour.covariance == _NO_COVARIANCE or distance == 0.0:
        return 0.0
    return uncertainty_allowance(cfg, neighbour.covariance, (dn / distance, de / distance))

"""A vehicle's DR track as the estimators see it: samples in, a pose at any time out.

Samples come from the vehicle's own :class:`~coopnav.messages.NavSample`
stream, or, for the LV onboard, from its :class:`~coopnav.messages.StatusReport`
s (its reported DR position, course and speed at the send time). Between
samples positions are interpolated linearly; after the last one they are
dead-reckoned forward with its heading and speed. A pose from a status report
also carries the LV's plan (its current and next waypoints): after it the LV
is predicted along that plan (:func:`~coopnav.models.motion.follow_route`), so
a range taken while the LV turns onto its next leg is not paired with a point
extrapolated straight past the corner; between it and the next pose the
prediction is blended into that pose, which is exact at its own time.
"""

from __future__ import annotations

import bisect
import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from coopnav.frames import FloatArray, wrap_angle, wrap_scalar
from coopnav.messages import NavSample, StatusReport
from coopnav.models.motion import dead_reckon, fly_reported_plan

_LOG = logging.getLogger(__name__)
#: Answers :meth:`DrTrack.at` remembers: a node's time and the node before's (both asked again at a node).
_MEMO_SIZE = 2


@dataclass(frozen=True, slots=True)
class DrPose:
    """A DR pose at one time.

    Attributes:
        t: Time (s).
        north: DR north (m).
        east: DR east (m).
        heading: DR heading or reported course (rad).
        speed: Speed (m/s).
        depth: Depth (m).
        route: The waypoints the vehicle is known to fly next (a status report's plan).
    """

    t: float
    north: float
    east: float
    heading: float
    speed: float
    depth: float
    route: tuple[tuple[float, float], ...] = ()

    @classmethod
    def of(cls, sample: NavSample) -> DrPose:
        """A vehicle's own DR sample as a pose."""
        return cls(sample.t, sample.north, sample.east, sample.heading, sample.speed, sample.depth)

    @classmethod
    def from_report(cls, report: StatusReport) -> DrPose:
        """A status report as its sender's DR pose at the send time, with its plan."""
        return cls(report.t_sent, report.north, report.east, report.course, report.speed, report.depth, report.plan)

    def ahead(self, t: float) -> DrPose:
        """This pose carried forward to ``t``: along its route if it has one, else straight on.

        Along a route as :func:`~coopnav.models.motion.fly_reported_plan` has it.
        """
        dt = t - self.t
        if not self.route:
            north, east = dead_reckon(self.north, self.east, self.heading, self.speed, dt)
            return DrPose(t, north, east, self.heading, self.speed, self.depth)
        north, east, course, _ = fly_reported_plan(self.north, self.east, self.heading, self.speed, dt, self.route)
        return DrPose(t, north, east, course, self.speed, self.depth)


class DrTrack:
    """Time-ordered DR poses of one vehicle.

    Attributes:
        vehicle: The vehicle.
        out_of_order: Samples that arrived older than the newest one and were
            inserted in time order (counted, and warned about once).
        duplicates: Samples repeating an existing time, which replace it.
        forgotten: Samples dropped by :meth:`forget_before` (the origin is always kept).
    """

    def __init__(self, vehicle: str) -> None:
        """Start an empty track.

        Args:
            vehicle: The vehicle.
        """
        self.vehicle = vehicle
        self._t: list[float] = []
        self._poses: list[DrPose] = []
        self._origin: DrPose | None = None  # set once older samples are forgotten
        # The last answers of at(): a range's time is asked again by its node and by its odometry's
        # distance (and the node before's by that distance), each interpolated afresh before.
        self._memo: dict[float, DrPose] = {}
        self.out_of_order = 0
        self.duplicates = 0
        self.forgotten = 0

    def __len__(self) -> int:
        return len(self._poses)

    @property
    def poses(self) -> tuple[DrPose, ...]:
        """Every pose kept, in time order."""
        return tuple(self._poses)

    @property
    def origin(self) -> DrPose:
        """The first pose (the DR origin the drift model measures displacements from), even if forgotten."""
        return self._origin if self._origin is not None else self._poses[0]

    def forget_before(self, t: float) -> None:
        """Drop the samples no query at or after ``t`` needs (bounded memory on long missions).

        The newest sample at or before ``t`` stays, so :meth:`at` and
        :meth:`distance_between` are unchanged from ``t`` on; the origin is kept
        aside for :attr:`origin`. Before ``t`` the track then answers as if it
        started at its oldest kept sample.

        Args:
            t: The oldest time still to be asked about.
        """
        i = bisect.bisect_right(self._t, t) - 1
        if i <= 0:
            return
        if self._origin is None:
            self._origin = self._poses[0]
        del self._t[:i]
        del self._poses[:i]
        self._memo.clear()
        self.forgotten += i

    @property
    def last_t(self) -> float:
        """Time of the newest pose (``-inf`` when empty)."""
        return self._t[-1] if self._t else -math.inf

    def add(self, pose: DrPose) -> None:
        """Add a pose, keeping time order (an older one is inserted and counted).

        Args:
            pose: The pose.
        """
        if not self._t or pose.t > self._t[-1]:
            if self._t:
                # Only answers at or after the old newest sample were dead reckoned: they change now.
                last = self._t[-1]
                self._memo = {t: p for t, p in self._memo.items() if t < last}
            self._t.append(pose.t)
            self._poses.append(pose)
            return
        self._memo.clear()
        i = bisect.bisect_left(self._t, pose.t)
        if i < len(self._t) and self._t[i] == pose.t:
            self._poses[i] = pose
            self.duplicates += 1
            return
        if self.out_of_order == 0:
            _LOG.warning("%s: a DR sample at t=%.3f s arrived after t=%.3f s; sorted into place (counted)",
                         self.vehicle, pose.t, self._t[-1])  # fmt: skip
        self.out_of_order += 1
        self._t.insert(i, pose.t)
        self._poses.insert(i, pose)

    def at(self, t: float) -> DrPose:
        """The DR pose at ``t``: interpolated inside the track, dead-reckoned after it.

        Before the first sample the first pose is returned unchanged (there is
        no DR before the origin).

        Args:
            t: Time (s).

        Returns:
            The pose.

        Raises:
            ValueError: If the track is empty.
        """
        known = self._memo.get(t)
        if known is not None:
            return known
        pose = self._at(t)
        if len(self._memo) >= _MEMO_SIZE:
            del self._memo[next(iter(self._memo))]  # the oldest asked
        self._memo[t] = pose
        return pose

    def _at(self, t: float) -> DrPose:
        if not self._poses:
            raise ValueError(f"{self.vehicle}: no DR samples yet")
        i = bisect.bisect_right(self._t, t)
        if i == 0:
            return self._poses[0]
        p0 = self._poses[i - 1]
        if i == len(self._poses):
            return p0.ahead(t)
        p1 = self._poses[i]
        w = (t - p0.t) / (p1.t - p0.t)
        if p0.route:
            # The plan's prediction, with its miss at the next pose spread linearly over the gap.
            here, there = p0.ahead(t), p0.ahead(p1.t)
            return DrPose(t, here.north + w * (p1.north - there.north), here.east + w * (p1.east - there.east),
                          here.heading, here.speed, p0.depth + w * (p1.depth - p0.depth))  # fmt: skip
        heading = p0.heading + w * wrap_scalar(p1.heading - p0.heading)
        return DrPose(
            t, p0.north + w * (p1.north - p0.north), p0.east + w * (p1.east - p0.east), wrap_scalar(heading),
            p0.speed + w * (p1.speed - p0.speed), p0.depth + w * (p1.depth - p0.depth),
        )  # fmt: skip

    def poses_at(self, times: ArrayLike) -> FloatArray:
        """``(north, east, heading)`` of :meth:`at` for every time, as one ``(n, 3)`` array.

        Smoothing a whole log asks for a vehicle's DR at each of its own samples, tens of
        thousands of times; one Python call of :meth:`at` each was a tenth of the fleet
        view's graph time. Between two plain samples the interpolation is :meth:`at`'s
        arithmetic on arrays, so it gives the same floats; the times :meth:`at` treats
        otherwise (before the first sample, after the last, after a status report's plan)
        are asked of it one by one, so the rule stays in one place.

        Args:
            times: Times (s), any order.

        Returns:
            One row per time, equal to :meth:`at`'s pose.

        Raises:
            ValueError: If the track is empty.
        """
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        if not self._poses:
            raise ValueError(f"{self.vehicle}: no DR samples yet")
        at = np.array([(p.t, p.north, p.east, p.heading) for p in self._poses], dtype=np.float64)
        planned = np.array([bool(p.route) for p in self._poses])
        i = np.searchsorted(at[:, 0], t, side="right")
        inside = (i > 0) & (i < len(self._poses))
        inside[inside] = ~planned[i[inside] - 1]
        p0, p1 = at[i[inside] - 1], at[i[inside]]
        w = (t[inside] - p0[:, 0]) / (p1[:, 0] - p0[:, 0])
        out = np.empty((t.size, 3), dtype=np.float64)
        out[inside, 0] = p0[:, 1] + w * (p1[:, 1] - p0[:, 1])
        out[inside, 1] = p0[:, 2] + w * (p1[:, 2] - p0[:, 2])
        out[inside, 2] = wrap_angle(p0[:, 3] + w * wrap_angle(p1[:, 3] - p0[:, 3]))
        for j in np.flatnonzero(~inside).tolist():
            pose = self.at(float(t[j]))
            out[j] = (pose.north, pose.east, pose.heading)
        return out

    def distance_between(self, t0: float, t1: float) -> float:
        """DR distance travelled between two times (path length through the samples).

        Args:
            t0: Start time.
            t1: End time (>= t0).

        Returns:
            Metres.
        """
        if t1 <= t0:
            return 0.0
        lo, hi = bisect.bisect_right(self._t, t0), bisect.bisect_left(self._t, t1)
        # Leg by leg in time order, as a sum over pairs had it (the same floats), without the pairs:
        # a batch node's odometry sums its ~15 legs here, twice per range.
        a = self.at(t0)
        total = 0.0
        for b in self._poses[lo:hi]:
            total += math.hypot(b.north - a.north, b.east - a.east)
            a = b
        b = self.at(t1)
        return total + math.hypot(b.north - a.north, b.east - a.east)

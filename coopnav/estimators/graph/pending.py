"""Ranges waiting for dead reckoning to reach their time, released in time order.

A range joins the fleet graph at a node on each vehicle end, and a node needs that
vehicle's DR at the range's time. Logs interleave topics on their own clocks, so a
range often arrives before one end's DR has caught up with it; it waits here. A
range with an end never seen with DR waits too (its DR may start later), while the
ones behind it go on: it blocks nothing.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Literal

from coopnav.estimators.inputs import VehicleTracks
from coopnav.messages import RangeMeasurement

State = Literal["ready", "wait", "unknown"]


def range_state(rng: RangeMeasurement, tracks: VehicleTracks, beacons: Collection[str]) -> State:
    """``ready``, ``wait`` (a vehicle's DR has not reached its time) or ``unknown`` (a vehicle without DR).

    Args:
        rng: The range.
        tracks: Every vehicle's DR so far.
        beacons: Fixed beacons' names (no DR needed).

    Returns:
        Its state; ``wait`` wins over ``unknown``.
    """
    state: State = "ready"
    for end in (rng.src, rng.dst):
        if end in beacons:
            continue
        track = tracks.get(end)
        if track is None:
            state = "unknown"
        elif track.last_t < rng.t:
            return "wait"
    return state


class PendingRanges:
    """The ranges not yet in the graph, in time order."""

    def __init__(self, beacons: Collection[str]) -> None:
        """An empty queue.

        Args:
            beacons: Fixed beacons' names.
        """
        self._beacons = beacons
        self._ranges: list[RangeMeasurement] = []

    def __len__(self) -> int:
        """Ranges waiting."""
        return len(self._ranges)

    def push(self, rng: RangeMeasurement) -> None:
        """Queue a range."""
        self._ranges.append(rng)

    def ready(self, tracks: VehicleTracks) -> list[RangeMeasurement]:
        """Take out the ranges whose ends' DR covers them, in time order, up to the first that waits.

        Args:
            tracks: Every vehicle's DR so far.

        Returns:
            The ranges taken out, oldest first; those that wait, or have an end without DR, stay.
        """
        self._ranges.sort(key=lambda r: r.t)
        out: list[RangeMeasurement] = []
        keep: list[RangeMeasurement] = []
        for i, rng in enumerate(self._ranges):
            state = range_state(rng, tracks, self._beacons)
            if state == "wait":
                keep.extend(self._ranges[i:])
                break
            (out if state == "ready" else keep).append(rng)
        self._ranges = keep
        return out

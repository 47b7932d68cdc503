"""How the pose graph names and keys its variables: each vehicle's chain of keyframes, the range unknowns.

A vehicle's nodes are GTSAM multi-robot ``LabeledSymbol`` keys (``x``, the
vehicle's label, the node's index), so a key says whose node it is and which.
Each vehicle's odometry scale error (incremental modes) is ``k`` and its label.
Range unknowns (``s``) and beacons (``b``) are numbered in order of making.
Range unknowns are named by link: a link's bias by the link (``a~b``), the
common range scale ``range_scale``, and a link's own scale ``range_scale.a~b``.
"""

from __future__ import annotations

import bisect
import string
from dataclasses import dataclass, field

import gtsam

from coopnav.estimators.track import DrPose

#: One ``LabeledSymbol`` label per vehicle.
LABELS = string.ascii_lowercase + string.ascii_uppercase
#: Each variable type's key character (iSAM2's relinearisation thresholds are per character):
#: vehicles' nodes and odometry scale errors (``LabeledSymbol``), range unknowns and beacons (``Symbol``).
POSE_CHR, ODOMETRY_SCALE_CHR, RANGE_UNKNOWN_CHR, BEACON_CHR = "x", "k", "s", "b"
SCALE = "range_scale"


def scale_name(link: str) -> str:
    """The name of a link's own range scale unknown (``range_scale.a~b``)."""
    return f"{SCALE}.{link}"


def odometry_scale_key(label: str) -> int:
    """The key of a vehicle's odometry scale unknown (``k``, its chain's label, 0)."""
    return int(gtsam.LabeledSymbol(ord(ODOMETRY_SCALE_CHR), ord(label), 0).key())


def is_scale(name: str) -> bool:
    """Whether a range unknown's name is a scale's (common or a link's), not a link bias's."""
    return name == SCALE or name.startswith(SCALE + ".")


@dataclass(slots=True)
class Chain:
    """One vehicle's keyframes: keys, times and the DR poses they were made from.

    ``made`` counts every node ever made; with bounded history the lists keep
    the origin (index 0) and the recent nodes only (:meth:`forget_before`).
    """

    label: str
    keys: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    dr: list[DrPose] = field(default_factory=list)
    made: int = 0

    def append(self, dr: DrPose) -> int:
        """Make the next node from a DR pose; its key."""
        key = int(gtsam.LabeledSymbol(ord(POSE_CHR), ord(self.label), self.made).key())
        self.made += 1
        self.keys.append(key)
        self.times.append(dr.t)
        self.dr.append(dr)
        return key

    @property
    def pruned(self) -> bool:
        """Whether nodes between the origin and the oldest kept one were forgotten."""
        return self.made > len(self.keys)

    def index(self, t: float) -> int:
        """The index of the newest node at or before ``t`` (the origin for earlier times)."""
        return max(0, bisect.bisect_right(self.times, t) - 1)

    def forget_before(self, t: float) -> None:
        """Drop the nodes (but the origin) older than ``t``."""
        n = bisect.bisect_left(self.times, t, lo=1)
        if n > 1:
            del self.keys[1:n], self.times[1:n], self.dr[1:n]

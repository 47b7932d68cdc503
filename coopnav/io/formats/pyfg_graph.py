"""A planar PyFG factor graph as typed, immutable records, and PyFG's variable names.

PyFG is the text format of the MIT Marine Robotics Group's PyFactorGraph, in
which the range-aided SLAM benchmarks are published. A pose variable is named
by its robot's letter and its index along the robot's chain (``A0``, ``B12``;
``L`` is kept for landmarks: ``L0``, ``L3``). Covariances are stored as the
upper triangle row by row (``c_xx c_xy c_xt c_yy c_yt c_tt`` for a pose): the
order PyFactorGraph's ``load_symmetric_matrix_column_major`` reads.
:mod:`coopnav.io.formats.pyfg` reads and writes these records.
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass

#: Robot letters in PyFactorGraph's order: A-Z without L, which names landmarks.
ROBOT_LETTERS = tuple(c for c in string.ascii_uppercase if c != "L")
LANDMARK_LETTER = "L"
#: A variable's name: one capital letter and a non-negative index.
_NAME = re.compile(r"(?P<letter>[A-Z])(?P<index>0|[1-9][0-9]*)")

Cov3 = tuple[float, float, float]
Cov6 = tuple[float, float, float, float, float, float]


def split_name(name: str) -> tuple[str, int] | None:
    """A variable name's letter and index (``"B12"`` -> ``("B", 12)``), or ``None`` if it is no PyFG name."""
    m = _NAME.fullmatch(name)
    return (m["letter"], int(m["index"])) if m else None


def is_landmark(name: str) -> bool:
    """Whether a (valid) variable name names a landmark."""
    return name.startswith(LANDMARK_LETTER)


@dataclass(frozen=True, slots=True)
class PoseVertex:
    """``VERTEX_SE2 t name x y theta``: a pose variable and its value (the benchmarks' truth)."""

    t: float
    name: str
    x: float
    y: float
    theta: float


@dataclass(frozen=True, slots=True)
class LandmarkVertex:
    """``VERTEX_XY name x y``: a landmark (a fixed beacon) and its position."""

    name: str
    x: float
    y: float


@dataclass(frozen=True, slots=True)
class PosePrior:
    """``VERTEX_SE2:PRIOR t name x y theta`` and a 3x3 covariance (upper triangle)."""

    t: float
    name: str
    x: float
    y: float
    theta: float
    covariance: Cov6


@dataclass(frozen=True, slots=True)
class LandmarkPrior:
    """``VERTEX_XY:PRIOR t name x y`` and a 2x2 covariance (upper triangle)."""

    t: float
    name: str
    x: float
    y: float
    covariance: Cov3


@dataclass(frozen=True, slots=True)
class PoseEdge:
    """``EDGE_SE2 t base to dx dy dtheta`` and a covariance: ``to``'s pose in ``base``'s frame.

    Between consecutive poses of one robot it is odometry; otherwise a loop closure.
    """

    t: float
    base: str
    to: str
    dx: float
    dy: float
    dtheta: float
    covariance: Cov6

    @property
    def is_odometry(self) -> bool:
        """Whether it joins a robot's pose to the next one (PyFactorGraph's test)."""
        a, b = split_name(self.base), split_name(self.to)
        return a is not None and b is not None and a[0] == b[0] and a[1] + 1 == b[1]


@dataclass(frozen=True, slots=True)
class LandmarkEdge:
    """``EDGE_SE2_XY t pose landmark dx dy`` and a 2x2 covariance: the landmark seen from the pose."""

    t: float
    pose: str
    landmark: str
    dx: float
    dy: float
    covariance: Cov3


@dataclass(frozen=True, slots=True)
class RangeEdge:
    """``EDGE_RANGE t a b distance variance``: a range between two poses, or a pose and a landmark.

    PyFG stores the range's *variance* (m^2), not its sigma.
    """

    t: float
    a: str
    b: str
    distance: float
    variance: float


@dataclass(frozen=True, slots=True)
class PyfgGraph:
    """A whole planar PyFG file, each kind of line in file order.

    Attributes:
        poses: ``VERTEX_SE2`` lines.
        landmarks: ``VERTEX_XY`` lines.
        pose_priors: ``VERTEX_SE2:PRIOR`` lines.
        landmark_priors: ``VERTEX_XY:PRIOR`` lines.
        pose_edges: ``EDGE_SE2`` lines (odometry and loop closures).
        landmark_edges: ``EDGE_SE2_XY`` lines.
        ranges: ``EDGE_RANGE`` lines.
    """

    poses: tuple[PoseVertex, ...] = ()
    landmarks: tuple[LandmarkVertex, ...] = ()
    pose_priors: tuple[PosePrior, ...] = ()
    landmark_priors: tuple[LandmarkPrior, ...] = ()
    pose_edges: tuple[PoseEdge, ...] = ()
    landmark_edges: tuple[LandmarkEdge, ...] = ()
    ranges: tuple[RangeEdge, ...] = ()

    def robots(self) -> list[str]:
        """The robot letters with pose variables, in PyFactorGraph's order."""
        letters = {n[0] for n in (p.name for p in self.poses)}
        return [c for c in ROBOT_LETTERS if c in letters]

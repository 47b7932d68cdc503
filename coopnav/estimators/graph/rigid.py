"""What a rigid move of one vehicle's whole chain changes in the graph's error, evaluated on that part alone.

Moving every node of a chain by the same ``Pose2`` (composed on the left) leaves each
odometry factor between two of its nodes as it was: ``(m p1)^-1 (m p2) = p1^-1 p2``,
and a scaled odometry factor depends on its nodes through that increment too. What
changes is the chain's origin prior and every range from one of its nodes. A branch
re-check compares placements by the whole graph's error difference; on these factors
alone it is the same difference (up to rounding) at a cost that does not grow with
the rest of the graph (:meth:`~coopnav.estimators.graph.branches.BranchGuard.check_steps`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gtsam

if TYPE_CHECKING:  # the core moves chains with moved_rigidly: imported for the annotation only
    from coopnav.estimators.graph.core import PoseGraph


def moved_rigidly(values: gtsam.Values, keys: Iterable[int], move: Any) -> gtsam.Values:
    """A copy of ``values`` with each of ``keys`` held (a ``Pose2``) composed on the left by ``move``."""
    out = gtsam.Values(values)
    for key in keys:
        if out.exists(key):
            out.update(key, move.compose(out.atPose2(key)))
    return out


@dataclass(frozen=True)
class MovedPart:
    """The factors a rigid move of a chain changes, at some values.

    Attributes:
        graph: Those factors.
        values: The values (a copy: every variable of ``graph``).
        keys: The chain's nodes among their variables.
        base: ``graph``'s error at ``values``.
        ranges: How many of the ranges given are in it (the newest).
    """

    graph: gtsam.NonlinearFactorGraph
    values: gtsam.Values
    keys: tuple[int, ...]
    base: float
    ranges: int

    def delta(self, move: Any) -> float:
        """Twice the error's rise (the robust chi-square's) when the chain is moved by ``move`` (a ``Pose2``)."""
        return 2.0 * (float(self.graph.error(moved_rigidly(self.values, self.keys, move))) - self.base)


def moved_part(
    core: PoseGraph, vehicle: str, ranges: Iterable[tuple[int, Any]], in_graph: gtsam.Values, values: gtsam.Values
) -> MovedPart:
    """The part of the graph a rigid move of ``vehicle``'s chain changes.

    Args:
        core: The graph (its origin prior of the vehicle).
        vehicle: The vehicle whose chain moves.
        ranges: ``(node key, range factor or None)`` of every range from one of its nodes,
            newest first; those up to the first whose variables are not all in ``in_graph``
            are the part (a fixed-lag window's own ranges: the older ones left it with their
            nodes).
        in_graph: The variables the solver holds.
        values: The values to evaluate at (holding every variable of the part).

    Returns:
        The part.
    """
    graph = gtsam.NonlinearFactorGraph()
    keys: list[int] = []
    used = 0
    for key, factor in ranges:
        # None: a range whose factor was let go when it left the window (and every older one did).
        if factor is None or not all(in_graph.exists(k) for k in factor.keys()):  # noqa: SIM118 (a KeyVector)
            break  # older ranges left the window before this one
        graph.add(factor)
        keys.append(key)
        used += 1
    prior = core.origin_priors[vehicle]
    origin = prior.keys()[0]
    if in_graph.exists(origin):
        graph.add(prior)
        keys.append(origin)
    copy = gtsam.Values(values)
    # Ranges at one time share a node: each node moves once.
    return MovedPart(graph, copy, tuple(dict.fromkeys(keys)), float(graph.error(copy)), used)

"""Ranges with bias or scale unknowns folded into built-in factors: a C++-only graph for Levenberg-Marquardt.

A range with a scale unknown, or a bias between two vehicles, is a Python
``CustomFactor`` (:func:`~coopnav.estimators.graph.factors.custom_range_factor`),
called at every linearisation. :func:`~coopnav.estimators.graph.polish.polish`
runs its Levenberg-Marquardt stage on a proxy graph and its Gauss-Newton steps on
the graph itself, which free whatever the proxy held. Here the proxy holds the range
unknowns at the start's values (:meth:`~coopnav.estimators.graph.profile.UnknownRange.folded`,
the batch's profile fold): each custom range becomes the built-in factor of the same
whitened error, and the unknowns keep their priors. The stage then costs C++ time
only (a Plaza1 fleet batch with a range scale: 292 of 360 s were spent in one run on
the custom factors' graph).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import gtsam

from coopnav.estimators.graph.profile import UnknownRange


def _theta(values: gtsam.Values, ranges: Iterable[UnknownRange]) -> dict[int, float]:
    return {k: values.atDouble(k) for u in ranges for k in (u.bias, u.scale) if k is not None and values.exists(k)}


def _folded(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, ranges: list[UnknownRange],
            pick: Callable[[int, Any], UnknownRange | None]) -> gtsam.NonlinearFactorGraph:  # fmt: skip
    """``graph`` with every factor ``pick`` names a custom range of made built-in; empty slots dropped."""
    theta = _theta(values, ranges)
    noises: dict[tuple[float, str, float], Any] = {}
    out = gtsam.NonlinearFactorGraph()
    for i in range(graph.size()):
        f = graph.at(i)
        if f is None:
            continue
        u = pick(i, f)
        out.add(f if u is None else u.folded(theta, noises))
    return out


def folded_ranges(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values,
                  ranges: Sequence[UnknownRange]) -> gtsam.NonlinearFactorGraph:  # fmt: skip
    """``graph`` with each custom range, known by its index, made built-in at the unknowns ``values`` hold.

    Args:
        graph: The factors (those at the ranges' indices custom).
        values: Values holding the unknowns.
        ranges: The custom ranges, by their index into ``graph``.

    Returns:
        The proxy graph: every factor at its position.
    """
    if not ranges:
        return graph
    at = {u.index: u for u in ranges}
    return _folded(graph, values, list(ranges), lambda i, _: at.get(i))


def unknown_keys(u: UnknownRange) -> tuple[int, ...]:
    """The custom factor's keys, in the order it is made with: the two ends, the bias, the scale."""
    return (*u.keys, *(k for k in (u.bias, u.scale) if k is not None))


def folded_matching(graph: gtsam.NonlinearFactorGraph, values: gtsam.Values,
                    ranges: Iterable[UnknownRange]) -> gtsam.NonlinearFactorGraph:  # fmt: skip
    """``graph`` with each custom range found by its keys (a solver's own factors) made built-in.

    An incremental solver holds its factors in its own slots, so the ranges are matched
    by their keys, in the order they were added where several share them. A mismatch
    (another range of the same keys) costs only the proxy's fidelity: the Gauss-Newton
    steps that follow run on ``graph`` itself.

    Args:
        graph: The factors (some custom ranges; empty slots are dropped).
        values: Values holding the unknowns.
        ranges: The custom ranges, in the order they were added.

    Returns:
        The proxy graph.
    """
    queues: dict[tuple[int, ...], deque[UnknownRange]] = {}
    for u in ranges:
        queues.setdefault(unknown_keys(u), deque()).append(u)
    if not queues:
        return graph
    every = [u for q in queues.values() for u in q]

    def pick(_: int, f: Any) -> UnknownRange | None:
        queue = queues.get(tuple(f.keys()))
        return queue.popleft() if queue else None

    return _folded(graph, values, every, pick)

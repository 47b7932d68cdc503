"""A scored case solved by :mod:`benchmarks.plain_gtsam`: the floor coopnav's graphs are measured against.

The hand-written GTSAM script builds its graph from a bag's arrays; here the same
:class:`~benchmarks.plain_gtsam.Log` is made from a case's message stream, so a bench of
in-memory logs (``coopnav bench foreign``) can put the plain script's row beside coopnav's
on the same problem: coopnav's default numbers (:func:`benchmarks.speed_plain.plain_settings`,
the graph ``fg-batch --calibrate off`` builds), Levenberg-Marquardt from dead reckoning, no
global start, no calibration. What it scores is the smoothed correction at every range, as
the smoothed estimators are scored.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

import numpy as np

from benchmarks import plain_gtsam
from benchmarks.estimator_cases import Case
from benchmarks.speed_plain import plain_settings
from coopnav.consistency import nees
from coopnav.estimators.graph import GraphConfig
from coopnav.eval import distances
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate

#: The pair the plain script smooths: (LV, FV), the FV's origin the gauge.
PAIR = ("lv", "fv")


def plain_log(stream: Iterable[Message]) -> plain_gtsam.Log:
    """The plain script's arrays from a message stream (DR samples and ranges; nothing else is read).

    Args:
        stream: The messages.

    Returns:
        Each vehicle's DR in time order and the ranges in time order.
    """
    samples: dict[str, list[tuple[float, float, float, float, float]]] = {}
    ranges: list[tuple[float, str, str, float, float]] = []
    count = 0
    for msg in stream:
        if isinstance(msg, NavSample):
            samples.setdefault(msg.vehicle, []).append((msg.t, msg.north, msg.east, msg.heading, msg.depth))
        elif isinstance(msg, RangeMeasurement):
            ranges.append((msg.t, msg.src, msg.dst, msg.range_m, msg.sigma_m))
        else:
            continue
        count += 1
    tracks = {}
    for vehicle, rows in samples.items():
        a = np.array(sorted(rows), dtype=np.float64)
        tracks[vehicle] = plain_gtsam.Track(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4])
    ranges.sort(key=lambda r: r[0])
    return plain_gtsam.Log(tracks, np.array([r[0] for r in ranges]), [r[1] for r in ranges], [r[2] for r in ranges],
                           np.array([r[3] for r in ranges]), np.array([r[4] for r in ranges]), count)  # fmt: skip


def plain_score(case: Case, config: GraphConfig | None = None) -> dict[str, Any]:
    """The plain script's smoothed correction scored at the case's times, as ``estimators_bench.score`` scores.

    A score time the script has no range node at (a range its DR does not cover, such as
    one stamped after the last DR sample) takes the correction of the latest node before
    it, as a user holding the script's output would.

    Args:
        case: The case.
        config: The graph numbers (default: coopnav's, ``calibrate="off"``).

    Returns:
        ``errors`` and ``nees`` at every score time, ``wall_s``, and ``initial_error`` and
        ``final_error`` (the graph's cost at DR and at its solution).

    Raises:
        ValueError: If the script made no range node before the first score time.
    """
    settings = plain_settings(config or GraphConfig(calibrate="off"), PAIR[1], PAIR)
    started = time.perf_counter()
    log = plain_log(case.stream)
    graph = plain_gtsam.build(log, settings)
    values = plain_gtsam.solve(graph.factors, graph.initial)
    times, offsets, covs = plain_gtsam.corrections(graph, values)
    wall = time.perf_counter() - started
    at = np.searchsorted(times, case.times, side="right") - 1
    if times.size == 0 or at[0] < 0:
        raise ValueError(f"the plain graph has no range node at or before t = {case.times[0]:.3f} s")
    errors = distances(offsets[at], case.truth)
    estimates = [RelativeEstimate(float(t), float(o[0]), float(o[1]), (c[0][0], c[0][1], c[1][0], c[1][1]))
                 for t, o, c in zip(case.times, offsets[at], covs[at].tolist(), strict=True)]  # fmt: skip
    values_nees = [nees(e, truth) for e, truth in zip(estimates, case.truth, strict=True)]
    return {"errors": errors.tolist(), "nees": values_nees, "wall_s": wall,
            "initial_error": graph.factors.error(graph.initial), "final_error": graph.factors.error(values),
            "held": int(np.sum(~np.isin(case.times, times)))}  # fmt: skip

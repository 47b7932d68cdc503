"""Known-noise logs for the calibration tests: two robots circling a yard, ranged every 5 s."""

from __future__ import annotations

import dataclasses

import numpy as np

from coopnav.estimators.graph import GraphConfig, PairGraph
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.protocol import Pair
from coopnav.messages import Message, NavSample, RangeMeasurement

PAIR = Pair(fv="fv", lv="lv")
EVERY_S = 5
STATED = 0.5


def log(range_sigma: float, along: float = 0.0, scale_lv: float = 0.0, seed: int = 3) -> list[Message]:
    """Ten minutes of two robots circling a yard; DR off by one along-track error per DR metre per
    range interval (the graph's model) and an LV scale error; ranges every 5 s, stated 0.5 m."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 601.0)
    lv = np.stack([20 * np.sin(t / 40), 20 * np.cos(t / 40)], -1)
    fv = np.stack([15 * np.cos(t / 55) + 50, 12 * np.sin(t / 35) - 4], -1)
    idx = np.arange(EVERY_S, t.size - 1, EVERY_S)
    msgs: list[Message] = []
    for name, x, s in (("lv", lv, scale_lv), ("fv", fv, 0.0)):
        v = np.diff(x, axis=0)
        course = np.arctan2(v[:, 1], v[:, 0])
        interval = np.searchsorted(idx, np.arange(v.shape[0]), side="right")
        e = along * rng.standard_normal(idx.size + 1)[interval]
        length = np.hypot(v[:, 0], v[:, 1]) * (1 + s)
        first = np.concatenate([[0], idx])[interval]
        err = np.stack([np.cos(course[first]), np.sin(course[first])], -1) * (e * length)[:, None]
        d = np.vstack([x[0], x[0] + np.cumsum((1 + s) * (v + err), axis=0)])
        heading = np.concatenate([course, course[-1:]])
        msgs += [NavSample(float(ti), name, float(p[0]), float(p[1]), 0.0, float(h), 1.0)
                 for ti, p, h in zip(t, d, heading, strict=True)]  # fmt: skip
    ranges = np.linalg.norm(lv[idx] - fv[idx], axis=-1) + range_sigma * rng.standard_normal(idx.size)
    stamps = t[idx] + 1e-3
    msgs += [RangeMeasurement(float(ti), "fv", "lv", float(r), STATED) for ti, r in zip(stamps, ranges, strict=True)]
    msgs.sort(key=lambda m: float(getattr(m, "t", 0.0)))
    return msgs


def solved(msgs: list[Message], config: GraphConfig) -> PairGraph:
    """The pair graph over a log, finalised under ``config``'s noise as given (not calibrated)."""
    graph = PairGraph(dataclasses.replace(config, calibrate="off"))
    for m in msgs:
        graph.add(m)
    graph.finalize()
    return graph


def solved_core(msgs: list[Message], config: GraphConfig) -> PoseGraph:
    """The core of :func:`solved`."""
    return solved(msgs, config).core

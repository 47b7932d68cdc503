"""The calibration bench's logs: three classes whose true noise is not the graph's defaults.

DR is made as the graph models it.

See :mod:`benchmarks.calibration_bench` for the classes and how they are scored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from benchmarks.estimator_cases import Case
from benchmarks.foreign_bench import _tracks
from coopnav.estimators.parts import OdometryNoise
from coopnav.estimators.protocol import Pair
from coopnav.frames import FloatArray
from coopnav.messages import Message, NavSample, RangeMeasurement

#: The logs' default seed.
SEED = 12
PAIR = Pair(fv="fv", lv="lv")

#: Every log states the AUV modem's 0.5 m sigma on its ranges, whatever their true noise.
STATED_SIGMA_M = 0.5


@dataclass(frozen=True, slots=True)
class LogClass:
    """One class of log: its tracks and true noise.

    Attributes:
        tracks: Which :func:`benchmarks.foreign_bench._tracks` log's true tracks.
        every_s: Seconds between ranges (and so between keyframes).
        odometry: The true DR noise (both vehicles).
        scales: The true ``(LV, FV)`` odometry scale errors.
        biases_deg: The ``(LV, FV)`` compass biases.
        range_sigma_m: The true range noise.
    """

    tracks: str
    every_s: int
    odometry: OdometryNoise
    scales: tuple[float, float]
    biases_deg: tuple[float, float]
    range_sigma_m: float


CLASSES: dict[str, LogClass] = {
    "ground-robot": LogClass("ugv-low-noise", 2, OdometryNoise(0.02, 0.01, 10.0), (0.05, -0.05), (2.0, -1.5), 0.05),
    "auv": LogClass("noise-x10", 10, OdometryNoise(0.0024, 0.0012, 0.6), (0.005, -0.004), (-3.0, 3.0), 0.5),
    "sloppy-modem": LogClass("noise-x10", 10, OdometryNoise(), (0.003, -0.003), (-2.0, 2.0), 5.0),
}


def held_dr(
    truth: FloatArray, keyframes: npt.NDArray[np.int64], cls: LogClass, scale: float, bias_deg: float,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """DR at 1 Hz with the graph's noise model, and its logged heading.

    Between keyframes (samples ``keyframes``) one along/cross error per DR metre,
    drawn in the frame of the interval's first step, and one heading offset, which
    walks at each keyframe; the DR step is ``(1 + s)`` times the true one.

    Args:
        truth: True positions ``(n, 2)`` at 1 Hz.
        keyframes: Sample indices of the ranges.
        cls: The log's noise.
        scale: This vehicle's scale error.
        bias_deg: Its compass bias.
        rng: Random numbers.

    Returns:
        ``(positions, headings)``.
    """
    v = np.diff(truth, axis=0)
    course = np.arctan2(v[:, 1], v[:, 0])
    interval = np.searchsorted(keyframes, np.arange(v.shape[0]), side="right")
    count = int(keyframes.size) + 1
    walk = math.radians(cls.odometry.heading_walk_deg_per_sqrt_h) * math.sqrt(cls.every_s / 3600.0)
    offset = math.radians(bias_deg) + np.concatenate([[0.0], np.cumsum(walk * rng.standard_normal(count - 1))])
    errors = rng.standard_normal((count, 2)) * [cls.odometry.along_sigma_frac, cls.odometry.cross_sigma_frac]
    first = np.concatenate([[0], keyframes])[interval]  # each step's interval's first step
    c0, s0 = np.cos(course[first]), np.sin(course[first])
    e = errors[interval]
    length = np.hypot(v[:, 0], v[:, 1]) * (1.0 + scale)  # DR metres
    err = np.stack([c0 * e[:, 0] - s0 * e[:, 1], s0 * e[:, 0] + c0 * e[:, 1]], -1) * length[:, None]
    # The factor divides the DR step by (1 + s), leaving the error per DR metre the graph models.
    step = (1.0 + scale) * (v + err)
    b = offset[interval]
    cb, sb = np.cos(b), np.sin(b)
    turned = np.stack([cb * step[:, 0] - sb * step[:, 1], sb * step[:, 0] + cb * step[:, 1]], -1)
    positions = np.vstack([truth[0], truth[0] + np.cumsum(turned, axis=0)])
    headings = np.concatenate([course + b, [course[-1] + b[-1]]])
    return positions, headings


def case(name: str, seed: int = SEED) -> Case:
    """One log of a class, as a scored case (truth: the correction at each range).

    Args:
        name: A key of :data:`CLASSES`.
        seed: The random numbers' seed.

    Returns:
        The case (no Cramér-Rao bound).
    """
    cls = CLASSES[name]
    rng = np.random.default_rng(seed)
    t, lv, fv = _tracks(cls.tracks)
    idx = np.arange(cls.every_s, t.size - 1, cls.every_s)
    drs = [held_dr(x, idx, cls, sc, bi, rng) for x, sc, bi in zip((lv, fv), cls.scales, cls.biases_deg, strict=True)]
    msgs: list[Message] = []
    for vehicle, (d, heading) in zip(("lv", "fv"), drs, strict=True):
        speed = np.concatenate([np.hypot(*np.diff(d, axis=0).T), [0.0]])
        msgs += [NavSample(float(ti), vehicle, float(p[0]), float(p[1]), 0.0, float(h), float(s))
                 for ti, p, h, s in zip(t, d, heading, speed, strict=True)]  # fmt: skip
    measured = np.linalg.norm(lv[idx] - fv[idx], axis=-1) + cls.range_sigma_m * rng.standard_normal(idx.size)
    times = t[idx] + 1e-3  # just after the DR sample, as a modem reply is stamped
    msgs += [RangeMeasurement(float(ti), "fv", "lv", float(max(r, 0.01)), STATED_SIGMA_M)
             for ti, r in zip(times, measured, strict=True)]  # fmt: skip
    msgs.sort(key=lambda m: float(getattr(m, "t", 0.0)))
    truth = (lv[idx] - drs[0][0][idx]) - (fv[idx] - drs[1][0][idx])
    return Case(tuple(msgs), times, truth, np.full((idx.size, 2, 2), np.nan))

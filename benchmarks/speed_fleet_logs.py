"""A synthetic fleet log for ``coopnav bench speed``: N vehicles, one range at a time round the pairs.

The two-vehicle generator's model (:mod:`benchmarks.speed_logs`: rasters over
one square, a constant compass bias and speed scale, white DR noise, Euler DR
from a shifted origin) for ``n`` vehicles: odd ones fly north-south legs, even
ones east-west, each starting its pattern at its own phase so they are apart.
Every ``range_every`` DR samples one range is taken (true slant range plus
noise), the pairs taken in turn (one acoustic channel). DR and ground truth
at every sample, as the two-vehicle log has them. The default (5 vehicles,
6 h, DR at 2.7 Hz, a range every 8 samples) is ~590 000 messages, the size of
the 5-robot log issue 15 measured.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from benchmarks.synthetic_paths import along_path, raster
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

_SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True, slots=True)
class FleetSpec:
    """What to generate (the two-vehicle :class:`~benchmarks.speed_logs.LogSpec`'s numbers, per vehicle).

    Attributes:
        hours: Mission length.
        vehicles: How many (named ``auv1``...).
        seed: Seed of every draw.
        dr_rate_hz: DR and truth samples per second.
        range_every: DR samples between ranges.
        range_sigma_m: Range noise (m).
        speed_mps: Speed through the water.
        bias_deg: Compass bias of vehicle ``k``: ``bias_deg * (-1)^k * (1 + k / n)``.
        scale: Speed scale error of vehicle ``k``: ``scale * (-1)^k``.
        heading_noise_deg: White heading noise.
        speed_noise_mps: White speed noise.
        origin_sigma_m: DR origin error.
        area_m: Side of the square.
        leg_spacing_m: Raster leg spacing.
        depth_step_m: Vehicle ``k`` is at depth ``10 + k * depth_step_m``.
    """

    hours: float = 6.0
    vehicles: int = 5
    seed: int = 0
    dr_rate_hz: float = 2.7
    range_every: int = 8
    range_sigma_m: float = 1.0
    speed_mps: float = 1.5
    bias_deg: float = 1.5
    scale: float = 0.002
    heading_noise_deg: float = 0.2
    speed_noise_mps: float = 0.01
    origin_sigma_m: float = 0.5
    area_m: float = 1500.0
    leg_spacing_m: float = 150.0
    depth_step_m: float = 5.0


def fleet_messages(spec: FleetSpec) -> Iterator[Message]:
    """The fleet's records in time order: every vehicle's DR and truth at a sample, then its range.

    Args:
        spec: What to generate.

    Yields:
        The records.
    """
    rng = np.random.default_rng(spec.seed)
    n = round(spec.hours * _SECONDS_PER_HOUR * spec.dr_rate_hz) + 1
    dt = 1.0 / spec.dr_rate_hz
    t = np.arange(n, dtype=np.float64) * dt
    names = [f"auv{k + 1}" for k in range(spec.vehicles)]
    cols = []
    for k in range(spec.vehicles):
        phase = spec.area_m * k / spec.vehicles
        pos, heading = along_path(raster(spec.area_m, spec.leg_spacing_m, k % 2 == 0), spec.speed_mps * t + phase)
        sign = -1.0 if k % 2 else 1.0
        bias = math.radians(spec.bias_deg * sign * (1.0 + k / spec.vehicles))
        measured = heading + bias + rng.normal(0.0, math.radians(spec.heading_noise_deg), n)
        speed = np.maximum(spec.speed_mps * (1.0 + sign * spec.scale) + rng.normal(0.0, spec.speed_noise_mps, n), 0.0)
        step = speed[:, None] * dt * np.stack([np.cos(measured), np.sin(measured)], axis=-1)
        start = pos[0] + rng.normal(0.0, spec.origin_sigma_m, 2)
        dr = start + np.concatenate([np.zeros((1, 2)), np.cumsum(step[:-1], axis=0)])
        wrapped = np.angle(np.exp(1j * measured))
        depth = 10.0 + k * spec.depth_step_m
        cols.append((names[k], depth, dr.tolist(), wrapped.tolist(), speed.tolist(), pos.tolist(), heading.tolist()))
    pairs = itertools.cycle(itertools.combinations(range(spec.vehicles), 2))
    times = t.tolist()
    for i, when in enumerate(times):
        for name, depth, dr_ne, dr_h, dr_s, _, _ in cols:
            yield NavSample(when, name, dr_ne[i][0], dr_ne[i][1], depth, dr_h[i], dr_s[i])
        for name, depth, _, _, _, true_ne, true_h in cols:
            yield GroundTruth(when, name, true_ne[i][0], true_ne[i][1], depth, true_h[i])
        if i and i % spec.range_every == 0:
            a, b = next(pairs)
            (_, za, *_, pa, _), (_, zb, *_, pb, _) = cols[a], cols[b]
            slant = math.hypot(pa[i][0] - pb[i][0], pa[i][1] - pb[i][1], za - zb)
            yield RangeMeasurement(when, names[a], names[b], abs(slant + rng.normal(0.0, spec.range_sigma_m)),
                                   spec.range_sigma_m)  # fmt: skip

"""Synthetic two-vehicle mission logs for ``coopnav bench speed``, of any length, seeded.

The closed-loop simulator runs at 2000-4000x real time, so a 72 h mission
would take a minute or two just to generate; this generator makes the same
kind of log in a few seconds, with the same message types, so the speed
benchmark times the estimators and not the world. It is deliberately simple
and honest about it:

- True tracks: the LV flies a north-south raster (lawnmower) and the FV an
  east-west one over the same area, both at constant speed and depth, each
  pattern flown forward then backward so a mission of any length stays inside
  the area (ranges stay a few hundred metres to ~2 km).
- DR (1 Hz ``NavSample``): integrated from a measured heading (truth plus a
  constant compass bias plus white noise) and a measured speed (truth times
  one plus a constant scale error, plus white noise), from the true start
  shifted by a small origin error: the drift model the factor graph assumes
  (constant bias, scale error, white noise), not the simulator's random walk.
- Ranges (every ``range_every_s``): the true slant range plus Gaussian noise
  of ``range_sigma_m``, FV to LV, no losses and no spurious ranges.
- Truth: ``GroundTruth`` at every DR sample, and the true correction
  ``(LV true - LV DR) - (FV true - FV DR)`` at every range time as an array.

Everything is generated as arrays (vectorised) an hour at a time, and the
message stream can be made lazily from those pieces
(:func:`stream_messages`), so a consumer that keeps no records (the
fixed-lag memory test) is charged neither for them nor for a day of arrays.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from benchmarks.synthetic_paths import along_path, raster
from coopnav.frames import FloatArray
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

_SECONDS_PER_HOUR = 3600.0
#: Samples generated, and turned into Python floats, at a time (an hour at 1 Hz).
_CHUNK = 3600


@dataclass(frozen=True, slots=True)
class LogSpec:
    """What to generate.

    Attributes:
        hours: Mission length.
        seed: Seed of every random draw.
        dr_rate_hz: DR (and ground truth) samples per second.
        range_every_s: Time between ranges.
        range_sigma_m: One-sigma range noise (m), also written into each range.
        speed_mps: Both vehicles' speed through the water.
        lv_bias_deg: The LV's constant compass bias.
        fv_bias_deg: The FV's constant compass bias.
        lv_scale: The LV's speed scale error (measured = true * (1 + scale)).
        fv_scale: The FV's speed scale error.
        heading_noise_deg: White noise on each DR heading sample.
        speed_noise_mps: White noise on each DR speed sample.
        origin_sigma_m: One-sigma error of each vehicle's DR origin (the graph's prior is 1 m).
        area_m: Side of the square both rasters cover.
        leg_spacing_m: Distance between raster legs.
        lv_depth_m: LV depth.
        fv_depth_m: FV depth.
    """

    hours: float
    seed: int = 0
    dr_rate_hz: float = 1.0
    range_every_s: float = 15.0
    range_sigma_m: float = 1.0
    speed_mps: float = 1.5
    # Inside the estimators' default prior (3 deg, 0.002): the drift the graph is told to expect.
    lv_bias_deg: float = 2.0
    fv_bias_deg: float = -1.5
    lv_scale: float = 0.002
    fv_scale: float = -0.001
    heading_noise_deg: float = 0.2
    speed_noise_mps: float = 0.01
    origin_sigma_m: float = 0.5
    area_m: float = 1500.0
    leg_spacing_m: float = 150.0
    lv_depth_m: float = 10.0
    fv_depth_m: float = 20.0

    @property
    def duration_s(self) -> float:
        """Mission length in seconds."""
        return self.hours * _SECONDS_PER_HOUR


@dataclass(frozen=True, slots=True)
class VehicleArrays:
    """One vehicle's sampled truth and DR.

    Attributes:
        name: Vehicle name.
        depth_m: Constant depth.
        true_ne: ``(n, 2)`` true positions.
        true_heading: ``(n,)`` true headings (rad).
        dr_ne: ``(n, 2)`` DR positions.
        dr_heading: ``(n,)`` DR (measured) headings.
        dr_speed: ``(n,)`` DR (measured) speeds.
    """

    name: str
    depth_m: float
    true_ne: FloatArray
    true_heading: FloatArray
    dr_ne: FloatArray
    dr_heading: FloatArray
    dr_speed: FloatArray


@dataclass(frozen=True, slots=True)
class SyntheticLog:
    """A generated mission.

    Attributes:
        spec: What was asked for.
        t: ``(n,)`` DR sample times.
        lv: The LV's arrays.
        fv: The FV's arrays.
        range_index: Indices into ``t`` of the range times.
        range_m: The measured slant ranges.
        true_correction: ``(m, 2)`` true correction at the range times.
    """

    spec: LogSpec
    t: FloatArray
    lv: VehicleArrays
    fv: VehicleArrays
    range_index: np.ndarray
    range_m: FloatArray
    true_correction: FloatArray

    @property
    def range_times(self) -> FloatArray:
        """Times of the ranges."""
        return np.asarray(self.t[self.range_index], dtype=np.float64)

    def stream(self, *, truth: bool = True) -> Iterator[Message]:
        """The FV's message stream in time order: both DR samples, then the range, at each time.

        Args:
            truth: Also yield ``GroundTruth`` at every sample (estimators ignore it).

        Yields:
            The records, made one at a time.
        """
        ranges = dict(zip(self.range_index.tolist(), self.range_m.tolist(), strict=True))
        sigma = self.spec.range_sigma_m
        for lo in range(0, self.t.size, _CHUNK):
            # Python floats a chunk at a time: whole-log lists would cost ~30 MB a day of log.
            hi = min(lo + _CHUNK, self.t.size)
            cols = [
                (v, v.dr_ne[lo:hi].tolist(), v.dr_heading[lo:hi].tolist(), v.dr_speed[lo:hi].tolist(),
                 v.true_ne[lo:hi].tolist(), v.true_heading[lo:hi].tolist())
                for v in (self.lv, self.fv)
            ]  # fmt: skip
            for j, t in enumerate(self.t[lo:hi].tolist()):
                for v, ne, heading, speed, _, _ in cols:
                    yield NavSample(t, v.name, ne[j][0], ne[j][1], v.depth_m, heading[j], speed[j])
                if truth:
                    for v, _, _, _, true_ne, true_heading in cols:
                        yield GroundTruth(t, v.name, true_ne[j][0], true_ne[j][1], v.depth_m, true_heading[j])
                if lo + j in ranges:
                    yield RangeMeasurement(t, self.fv.name, self.lv.name, ranges[lo + j], sigma)


def iter_chunks(spec: LogSpec) -> Iterator[SyntheticLog]:
    """The mission an hour (``_CHUNK`` samples) at a time, each chunk a :class:`SyntheticLog` of its own.

    DR is integrated across chunk boundaries, and every random draw is made in
    chunk order, so :func:`generate` (all chunks joined) and
    :func:`stream_messages` (one chunk in memory at a time) give the same mission.

    Args:
        spec: What to generate.

    Yields:
        Consecutive pieces of the mission (``range_index`` relative to each piece).
    """
    rng = np.random.default_rng(spec.seed)
    n = round(spec.duration_s * spec.dr_rate_hz) + 1
    dt = 1.0 / spec.dr_rate_hz
    every = round(spec.range_every_s * spec.dr_rate_hz)
    # The FV starts a third of the way round its pattern so the two are apart from the start.
    plans = [
        ("lv", raster(spec.area_m, spec.leg_spacing_m, True), 0.0, spec.lv_bias_deg, spec.lv_scale, spec.lv_depth_m),
        ("fv", raster(spec.area_m, spec.leg_spacing_m, False), spec.area_m / 3.0, spec.fv_bias_deg, spec.fv_scale,
         spec.fv_depth_m),
    ]  # fmt: skip
    origin_error = [rng.normal(0.0, spec.origin_sigma_m, 2) for _ in plans]
    carry: list[FloatArray | None] = [None] * len(plans)  # the DR position of each chunk's first sample
    for lo in range(0, n, _CHUNK):
        hi = min(lo + _CHUNK, n)
        t = np.arange(lo, hi, dtype=np.float64) * dt
        vehicles = []
        for j, (name, waypoints, offset, bias_deg, scale, depth) in enumerate(plans):
            pos, heading = along_path(waypoints, spec.speed_mps * t + offset)
            # DR from a biased, noisy compass and a scaled, noisy speed log, integrated forward (Euler).
            noise = rng.normal(0.0, math.radians(spec.heading_noise_deg), t.size)
            meas_heading = heading + math.radians(bias_deg) + noise
            meas_speed = np.maximum(spec.speed_mps * (1.0 + scale) + rng.normal(0.0, spec.speed_noise_mps, t.size), 0.0)
            step = meas_speed[:, None] * dt * np.stack([np.cos(meas_heading), np.sin(meas_heading)], axis=-1)
            first = pos[0] + origin_error[j] if carry[j] is None else carry[j]
            dr = first + np.concatenate([np.zeros((1, 2)), np.cumsum(step[:-1], axis=0)])
            carry[j] = dr[-1] + step[-1]
            wrapped = np.asarray(np.angle(np.exp(1j * meas_heading)), dtype=np.float64)  # in (-pi, pi] like a compass
            vehicles.append(VehicleArrays(name, depth, pos, heading, dr, wrapped, meas_speed))
        lv, fv = vehicles
        k = np.arange(lo, hi)
        index = np.flatnonzero((k % every == 0) & (k > 0))
        horizontal = np.hypot(*(fv.true_ne[index] - lv.true_ne[index]).T)
        slant = np.hypot(horizontal, spec.fv_depth_m - spec.lv_depth_m)
        measured = np.abs(slant + rng.normal(0.0, spec.range_sigma_m, index.size))
        correction = (lv.true_ne[index] - lv.dr_ne[index]) - (fv.true_ne[index] - fv.dr_ne[index])
        yield SyntheticLog(spec, t, lv, fv, index, measured, np.asarray(correction, dtype=np.float64).reshape(-1, 2))


def _joined(name: str, depth: float, parts: list[VehicleArrays]) -> VehicleArrays:
    fields = ("true_ne", "true_heading", "dr_ne", "dr_heading", "dr_speed")
    arrays = {f: np.concatenate([getattr(p, f) for p in parts]) for f in fields}
    return VehicleArrays(name, depth, **arrays)


def generate(spec: LogSpec) -> SyntheticLog:
    """Make a whole mission in memory.

    The true tracks are sampled at the DR rate, so each range falls on a DR sample
    (its true correction is then exact, with no interpolation).

    Args:
        spec: What to generate.

    Returns:
        The mission.
    """
    chunks = list(iter_chunks(spec))
    starts = np.cumsum([0] + [c.t.size for c in chunks[:-1]])
    return SyntheticLog(
        spec,
        np.concatenate([c.t for c in chunks]),
        _joined(chunks[0].lv.name, chunks[0].lv.depth_m, [c.lv for c in chunks]),
        _joined(chunks[0].fv.name, chunks[0].fv.depth_m, [c.fv for c in chunks]),
        np.concatenate([c.range_index + s for c, s in zip(chunks, starts, strict=True)]),
        np.concatenate([c.range_m for c in chunks]),
        np.concatenate([c.true_correction for c in chunks]),
    )


def stream_messages(spec: LogSpec, *, truth: bool = True) -> Iterator[Message]:
    """A mission's message stream made as it is read, one chunk in memory at a time.

    Args:
        spec: What to generate.
        truth: Also yield ``GroundTruth``.

    Yields:
        The records of :meth:`SyntheticLog.stream` of :func:`generate`'s mission.
    """
    for chunk in iter_chunks(spec):
        yield from chunk.stream(truth=truth)

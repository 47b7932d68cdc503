"""Offline smoothing of a whole fleet's log: every vehicle's DR and every range, in one factor graph.

Any number of vehicles, ranges between any pairs (:class:`~coopnav.estimators.graph.FleetGraph`
in batch mode: every range informs every time). Each vehicle's smoothed track is
given at each of its DR samples and, where the log has ground truth, scored
against it beside its raw DR.

The gauge: ranges between vehicles see only the fleet's shape, never a common
translation or rotation of all of it. Those are held by each vehicle's origin
prior (its DR start, which in the simulator is its true start). So every track
is scored twice: raw, in the frame the priors give, and after the one SE(2)
transform of the whole fleet that best fits the truth
(:func:`coopnav.pipeline.align.fit_se2`), which leaves only the shape error.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from coopnav.errors import CoopnavError
from coopnav.estimators.graph import FleetGraph, GraphConfig
from coopnav.estimators.track import DrTrack
from coopnav.frames import FloatArray
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement
from coopnav.pipeline.align import Se2, fit_se2
from coopnav.trajectory import Trajectory


def fleet_config() -> GraphConfig:
    """The fleet graph's settings for smoothing a log: batch, every other part at its default."""
    return GraphConfig()


@dataclass(frozen=True, slots=True)
class VehicleScore:
    """One vehicle's position errors against ground truth at its DR samples (m).

    Attributes:
        vehicle: The vehicle.
        samples: DR samples scored.
        dr_rmse_m: RMSE of its raw DR.
        dr_max_m: Largest DR error.
        raw_rmse_m: RMSE of the smoothed track, in the frame the origin priors give.
        raw_max_m: Its largest error.
        aligned_rmse_m: RMSE of the smoothed track after the fleet's SE(2) alignment.
        aligned_max_m: Its largest error.
    """

    vehicle: str
    samples: int
    dr_rmse_m: float
    dr_max_m: float
    raw_rmse_m: float
    raw_max_m: float
    aligned_rmse_m: float
    aligned_max_m: float


@dataclass(frozen=True, slots=True)
class FleetResult:
    """What smoothing one fleet log gives.

    Attributes:
        trajectories: Vehicle -> its smoothed track at each of its DR samples.
        scores: Vehicle -> its errors (empty without ground truth).
        alignment: The SE(2) fit of the whole fleet onto the truth (``None`` without it).
        ranges_in_log: Ranges between the vehicles smoothed (or their beacons) in the log.
        ranges_used: Ranges in the graph.
        keyframes: Pose nodes in the graph (all vehicles).
        build_s: Time to read the log into the graph (with its incremental start).
        solve_s: Time of the batch solve.
        wall_s: Total time, tracks at every DR sample included.
    """

    trajectories: Mapping[str, Trajectory]
    scores: Mapping[str, VehicleScore]
    alignment: Se2 | None
    ranges_in_log: int
    ranges_used: int
    keyframes: int
    build_s: float
    solve_s: float
    wall_s: float


def _rms(e: FloatArray) -> float:
    return float(np.sqrt(np.mean(e**2)))


def _truth(records: Sequence[Message], vehicles: Collection[str]) -> dict[str, FloatArray]:
    rows: dict[str, list[tuple[float, float, float]]] = {}
    for r in records:
        if isinstance(r, GroundTruth) and r.vehicle in vehicles:
            rows.setdefault(r.vehicle, []).append((r.t, r.north, r.east))
    out = {}
    for v, x in rows.items():
        a = np.array(sorted(x), dtype=np.float64)
        # Interpolation needs increasing times: a repeated time keeps its first row.
        out[v] = a[np.unique(a[:, 0], return_index=True)[1]]
    return out


def _dr(track: DrTrack) -> FloatArray:
    return np.array([(p.t, p.north, p.east) for p in track.poses], dtype=np.float64).reshape(-1, 3)


def _at(track: FloatArray, t: FloatArray) -> FloatArray:
    """``(n, 2)`` north, east of a ``(t, north, east)`` track at ``t``, linearly interpolated (held at its ends)."""
    return np.column_stack([np.interp(t, track[:, 0], track[:, 1]), np.interp(t, track[:, 0], track[:, 2])])


def score_fleet(
    trajectories: Mapping[str, Trajectory], dr: Mapping[str, FloatArray], truth: Mapping[str, FloatArray]
) -> tuple[dict[str, VehicleScore], Se2 | None]:
    """Score every vehicle's smoothed track and DR against the truth, raw and after one fleet alignment.

    Args:
        trajectories: Vehicle -> smoothed track.
        dr: Vehicle -> its DR, ``(t, north, east)`` rows in time order.
        truth: Vehicle -> its true track, the same form (interpolated to the track's times).

    Returns:
        ``(scores, alignment)``; empty and ``None`` when no vehicle has truth.
    """
    names = [v for v in trajectories if v in truth and len(truth[v]) and v in dr and len(dr[v])]
    if not names:
        return {}, None
    est = {v: trajectories[v].positions for v in names}
    true = {v: _at(truth[v], trajectories[v].t) for v in names}
    fit = fit_se2(np.vstack([est[v] for v in names]), np.vstack([true[v] for v in names]))
    scores = {}
    for v in names:
        e_dr = np.hypot(*(_at(dr[v], trajectories[v].t) - true[v]).T)
        e_raw = np.hypot(*(est[v] - true[v]).T)
        e_al = np.hypot(*(fit.apply(est[v]) - true[v]).T)
        scores[v] = VehicleScore(v, int(e_raw.size), _rms(e_dr), float(e_dr.max()), _rms(e_raw), float(e_raw.max()),
                                 _rms(e_al), float(e_al.max()))  # fmt: skip
    return scores, fit


def smooth_fleet(
    records: Sequence[Message], config: GraphConfig | None = None, vehicles: Collection[str] | None = None
) -> FleetResult:
    """Smooth every vehicle of a log together (batch) and score them against its ground truth.

    Args:
        records: The log's records, in time order.
        config: The graph's settings (default :func:`fleet_config`; give ``mode="batch"``
            for a smoothed answer).
        vehicles: Smooth only these vehicles and the ranges among them (default: every
            vehicle with DR).

    Returns:
        The result.

    Raises:
        CoopnavError: If no range joins the vehicles.
    """
    started = time.perf_counter()
    cfg = config or fleet_config()
    keep = set(vehicles) if vehicles is not None else {r.vehicle for r in records if isinstance(r, NavSample)}
    nodes = keep | set(cfg.beacons)
    graph = FleetGraph(cfg)
    ranges = 0
    for r in records:
        if isinstance(r, NavSample) and r.vehicle in keep:
            graph.add(r)
        elif isinstance(r, RangeMeasurement) and r.src in nodes and r.dst in nodes:
            graph.add(r)
            ranges += 1
    graph.flush()
    if graph.ranges_used == 0:
        raise CoopnavError(f"no usable range between the vehicles {sorted(keep)}; check the log and the names")
    built = time.perf_counter()
    graph.solution()
    solved = time.perf_counter()
    ranged = [v for v in graph.vehicles if graph.has_keyframes(v)]
    dr = {v: _dr(graph.tracks[v]) for v in ranged}
    trajectories = {v: graph.trajectory(v, dr[v][:, 0]) for v in ranged}
    scores, fit = score_fleet(trajectories, dr, _truth(records, trajectories))
    return FleetResult(trajectories, scores, fit, ranges, graph.ranges_used, graph.keyframes, built - started,
                       solved - built, time.perf_counter() - started)  # fmt: skip

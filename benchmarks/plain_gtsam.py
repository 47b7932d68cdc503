"""The reference for ``coopnav bench speed``: the same range graph written by hand with plain GTSAM.

What a competent GTSAM user would write to smooth a coopnav bag, with no coopnav
code in the loop (only numpy, gtsam and rosbags are imported):

1. Read the bag with ``rosbags`` directly: each vehicle's DR (``nav_msgs/Odometry``
   in NED on ``/coopnav/<vehicle>/dr``) into numpy arrays, the ranges
   (``AcousticRange``) with the modem ids the bag's own topic map names.
2. Build one ``NonlinearFactorGraph``: a ``Pose2`` node per vehicle at its DR
   origin and at every range time it takes part in (``x = north, y = east,
   theta = heading``); a prior on every origin (the gauge vehicle's tight, the
   others' loose by their unknown offset); a ``BetweenFactorPose2`` of the DR
   increment between consecutive nodes whose sigmas grow with the DR distance
   (and, for heading, with time); a ``RangeFactorPose2`` of the horizontal range
   under a Cauchy kernel. Initial values: the DR poses.
3. Solve: Levenberg-Marquardt to a 1e-12 cost change, then a few Gauss-Newton
   steps (these graphs are ill-conditioned along a common rotation, where LM
   stalls a few micrometres short).
4. Covariance (pair only): ``gtsam.Marginals``' joint marginal of both nodes at
   every range, mapped to the correction ``(LV - LV DR) - (FV - FV DR)``.
5. Tracks (fleet only, what ``coopnav smooth --fleet`` gives): every ranged
   vehicle's smoothed pose at each of its DR samples, the node before carried by
   the DR since it, in numpy.

:class:`Settings` holds every number of the graph; the bench fills it from
coopnav's defaults so the two graphs are the same by construction, and a test
checks they are (factor count, initial error, optimum).
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gtsam
import numpy as np
from rosbags.highlevel import AnyReader

_NS = 1e-9
_SECONDS_PER_HOUR = 3600.0
_LM_TOL = 1e-12
_LM_MAX_ITERATIONS = 100
_GN_MAX_ITERATIONS = 5
#: Gauss-Newton's end is kept unless it raised the cost beyond rounding.
_ROUNDING = 1e-9
_LABELS = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"


@dataclass(frozen=True, slots=True)
class Settings:
    """Every number of the graph.

    Attributes:
        gauge: The vehicle whose origin fixes the frame (its prior is ``origin_sigma_m``); if the
            log has no such vehicle, the first end of the first range.
        origin_sigma_m: The gauge origin's position sigma.
        offset_sigma_m: Another vehicle's origin position sigma (it is known only by ranges).
        heading_sigma_rad: Every origin's heading sigma (the compass bias).
        along_frac: DR sigma along track per metre.
        cross_frac: DR sigma across track per metre.
        walk_rad_per_sqrt_h: Heading random walk.
        min_sigma_m: Floor of the position sigmas.
        min_sigma_rad: Floor of the heading sigma.
        cauchy_k: The Cauchy kernel's width (range sigmas).
        pair: ``(lv, fv)``: only their ranges, LV node first; ``None``: every range, source first.
    """

    gauge: str
    origin_sigma_m: float
    offset_sigma_m: float
    heading_sigma_rad: float
    along_frac: float
    cross_frac: float
    walk_rad_per_sqrt_h: float
    min_sigma_m: float
    min_sigma_rad: float
    cauchy_k: float
    pair: tuple[str, str] | None = None


@dataclass(frozen=True, slots=True)
class Track:
    """One vehicle's DR as arrays (time order)."""

    t: np.ndarray
    north: np.ndarray
    east: np.ndarray
    heading: np.ndarray
    depth: np.ndarray

    def at(self, t: float) -> tuple[float, float, float, float]:
        """North, east, heading, depth at ``t`` (linear; the heading along the shorter way)."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        if i >= self.t.size - 1 or self.t[i] == t:
            return float(self.north[i]), float(self.east[i]), float(self.heading[i]), float(self.depth[i])
        w = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        turn = math.remainder(float(self.heading[i + 1] - self.heading[i]), math.tau)
        return (float(self.north[i] + w * (self.north[i + 1] - self.north[i])),
                float(self.east[i] + w * (self.east[i + 1] - self.east[i])),
                math.remainder(float(self.heading[i]) + w * turn, math.tau),
                float(self.depth[i] + w * (self.depth[i + 1] - self.depth[i])))  # fmt: skip

    def distance(self, t0: float, t1: float) -> float:
        """DR path length from ``t0`` to ``t1`` through the samples between."""
        inside = slice(int(np.searchsorted(self.t, t0, side="right")), int(np.searchsorted(self.t, t1, side="left")))
        a, b = self.at(t0), self.at(t1)
        n = np.concatenate([[a[0]], self.north[inside], [b[0]]])
        e = np.concatenate([[a[1]], self.east[inside], [b[1]]])
        return float(np.sum(np.hypot(np.diff(n), np.diff(e))))


@dataclass(frozen=True, slots=True)
class Log:
    """What the bag holds: DR per vehicle and the ranges (time order)."""

    tracks: dict[str, Track]
    range_t: np.ndarray
    range_src: list[str]
    range_dst: list[str]
    range_m: np.ndarray
    range_sigma_m: np.ndarray
    messages: int


def _msg(reader: AnyReader, raw: bytes, msgtype: str) -> Any:
    return reader.deserialize(raw, msgtype)


def read_bag(path: Path) -> Log:
    """Every DR sample and range of a coopnav bag, with rosbags."""
    with AnyReader([path]) as reader:
        topic_map = next(_msg(reader, raw, c.msgtype).data for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == "/coopnav/topic_map"]))  # fmt: skip
        spec = tomllib.loads(topic_map)
        dr = {v["dr"]: name for name, v in spec["vehicles"].items() if "dr" in v}
        ranges = {r["topic"]: r for r in spec.get("ranges", [])}
        columns: dict[str, list[tuple[float, ...]]] = {name: [] for name in dr.values()}
        rows: list[tuple[float, str, str, float, float]] = []
        messages = 0
        wanted = [c for c in reader.connections if c.topic in dr or c.topic in ranges]
        for conn, stamp, raw in reader.messages(wanted):
            msg = _msg(reader, raw, conn.msgtype)
            messages += 1
            if conn.topic in dr:
                p, q = msg.pose.pose.position, msg.pose.pose.orientation
                heading = math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)
                columns[dr[conn.topic]].append((stamp * _NS, p.x, p.y, heading, p.z))
            else:
                entry = ranges[conn.topic]
                modems = {int(k): v for k, v in entry["modems"].items()}
                rows.append((stamp * _NS, modems[msg.src], modems[msg.dest], float(msg.range_m), entry["sigma_m"]))
    tracks = {}
    for name, samples in columns.items():
        a = np.array(sorted(samples), dtype=np.float64).reshape(-1, 5)
        tracks[name] = Track(a[:, 0], a[:, 1], a[:, 2], np.remainder(a[:, 3] + math.pi, math.tau) - math.pi, a[:, 4])
    rows.sort(key=lambda r: r[0])
    return Log(tracks, np.array([r[0] for r in rows]), [r[1] for r in rows], [r[2] for r in rows],
               np.array([r[3] for r in rows]), np.array([r[4] for r in rows]), messages)  # fmt: skip


@dataclass(slots=True)
class Graph:
    """The factor graph, its DR initial values and each chain's node times and DR poses."""

    factors: gtsam.NonlinearFactorGraph = field(default_factory=gtsam.NonlinearFactorGraph)
    initial: gtsam.Values = field(default_factory=gtsam.Values)
    nodes: dict[str, list[tuple[float, int, gtsam.Pose2]]] = field(default_factory=dict)
    range_nodes: list[tuple[float, int, int]] = field(default_factory=list)


def build(log: Log, s: Settings) -> Graph:
    """The graph of every usable range (both ends' DR cover its time)."""
    g = Graph()
    gauge: str | None = s.gauge if s.gauge in log.tracks else None
    dr_noise = gtsam.noiseModel.Diagonal.Sigmas

    def node(vehicle: str, t: float) -> int:
        track = log.tracks[vehicle]
        chain = g.nodes.get(vehicle)
        if chain is None:  # a new chain: its origin node with its prior
            chain = g.nodes[vehicle] = []
            label = ord(_LABELS[len(g.nodes) - 1])
            origin = gtsam.Pose2(*track.at(float(track.t[0]))[:3])
            key = gtsam.LabeledSymbol(ord("x"), label, 0).key()
            pos = s.origin_sigma_m if vehicle == gauge else math.hypot(s.origin_sigma_m, s.offset_sigma_m)
            g.factors.add(gtsam.PriorFactorPose2(key, origin, dr_noise(np.array([pos, pos, s.heading_sigma_rad]))))
            g.initial.insert(key, origin)
            chain.append((float(track.t[0]), key, origin))
        t_prev, key_prev, pose_prev = chain[-1]
        if t == t_prev:
            return key_prev
        pose = gtsam.Pose2(*track.at(t)[:3])
        key = gtsam.LabeledSymbol(ord("x"), ord(_LABELS[list(g.nodes).index(vehicle)]), len(chain)).key()
        d, dt = track.distance(t_prev, t), t - t_prev
        walk = s.walk_rad_per_sqrt_h * math.sqrt(dt / _SECONDS_PER_HOUR)
        sigmas = np.array([max(s.min_sigma_m, s.along_frac * d), max(s.min_sigma_m, s.cross_frac * d),
                           max(s.min_sigma_rad, walk)])  # fmt: skip
        g.factors.add(gtsam.BetweenFactorPose2(key_prev, key, pose_prev.between(pose), dr_noise(sigmas)))
        g.initial.insert(key, pose)
        chain.append((t, key, pose))
        return key

    for t, src, dst, z, sigma in zip(log.range_t.tolist(), log.range_src, log.range_dst, log.range_m.tolist(),
                                     log.range_sigma_m.tolist(), strict=True):  # fmt: skip
        ends = (src, dst)
        if s.pair is not None:
            if set(ends) != set(s.pair):
                continue
            ends = s.pair
        tracks = [log.tracks[e] for e in ends]
        if any(t < tr.t[0] or t > tr.t[-1] for tr in tracks):
            continue  # DR does not cover it
        if any(g.nodes.get(e) and t < g.nodes[e][-1][0] for e in ends):
            continue  # older than a node already made
        gauge = ends[0] if gauge is None else gauge
        keys = [node(e, t) for e in ends]
        dz = tracks[0].at(t)[3] - tracks[1].at(t)[3]
        horizontal = math.sqrt(max(z * z - dz * dz, 0.0))
        kernel = gtsam.noiseModel.mEstimator.Cauchy.Create(s.cauchy_k)
        noise = gtsam.noiseModel.Robust.Create(kernel, gtsam.noiseModel.Isotropic.Sigma(1, sigma))
        g.factors.add(gtsam.RangeFactorPose2(keys[0], keys[1], horizontal, noise))
        g.range_nodes.append((t, keys[0], keys[1]))
    return g


def solve(graph: gtsam.NonlinearFactorGraph, initial: gtsam.Values) -> gtsam.Values:
    """Levenberg-Marquardt to the stopping rule, then Gauss-Newton steps (module docstring)."""
    lm = gtsam.LevenbergMarquardtParams()
    lm.setRelativeErrorTol(_LM_TOL)
    lm.setAbsoluteErrorTol(_LM_TOL)
    lm.setMaxIterations(_LM_MAX_ITERATIONS)
    values = gtsam.LevenbergMarquardtOptimizer(graph, initial, lm).optimize()
    gn = gtsam.GaussNewtonParams()
    gn.setLinearSolverType("MULTIFRONTAL_QR")
    gn.setRelativeErrorTol(_LM_TOL)
    gn.setAbsoluteErrorTol(_LM_TOL)
    gn.setMaxIterations(_GN_MAX_ITERATIONS)
    polished = gtsam.GaussNewtonOptimizer(graph, values, gn).optimize()
    return polished if graph.error(polished) <= graph.error(values) * (1.0 + _ROUNDING) else values


def corrections(g: Graph, values: gtsam.Values) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pair's correction and its covariance at every range time (the LV's node is the first end)."""
    marginals = gtsam.Marginals(g.factors, values)
    dr = {key: pose for chain in g.nodes.values() for _, key, pose in chain}
    times: list[float] = []
    offsets: list[np.ndarray] = []
    covs: list[np.ndarray] = []
    for t, lv, fv in g.range_nodes:
        if times and times[-1] == t:
            continue  # ranges at one time share their nodes
        jac = np.zeros((2, 6))
        offset = np.zeros(2)
        for key, sign, col in ((lv, 1.0, 0), (fv, -1.0, 3)):
            pose = values.atPose2(key)
            offset += sign * np.array([pose.x() - dr[key].x(), pose.y() - dr[key].y()])
            c, s = math.cos(pose.theta()), math.sin(pose.theta())
            jac[:, col : col + 2] = sign * np.array([[c, -s], [s, c]])  # body-frame position perturbations
        joint = marginals.jointMarginalCovariance(gtsam.KeyVector([lv, fv])).fullMatrix()
        times.append(t)
        offsets.append(offset)
        covs.append(jac @ joint @ jac.T)
    return np.array(times), np.array(offsets).reshape(-1, 2), np.array(covs).reshape(-1, 2, 2)


def tracks(log: Log, g: Graph, values: gtsam.Values) -> dict[str, np.ndarray]:
    """Each ranged vehicle's smoothed ``(north, east, heading)`` at every DR sample (step 5)."""
    out = {}
    for vehicle, chain in g.nodes.items():
        tr = log.tracks[vehicle]
        k = np.maximum(np.searchsorted([c[0] for c in chain], tr.t, side="right") - 1, 0)
        node = np.array([[p.x(), p.y(), p.theta()] for p in (values.atPose2(c[1]) for c in chain)])[k]
        dr = np.array([[p.x(), p.y(), p.theta()] for _, _, p in chain])[k]
        turn = node[:, 2] - dr[:, 2]  # the DR since the node, turned as the node was
        c, s, dn, de = np.cos(turn), np.sin(turn), tr.north - dr[:, 0], tr.east - dr[:, 1]
        heading = np.remainder(tr.heading + turn + math.pi, math.tau) - math.pi
        out[vehicle] = np.stack([node[:, 0] + c * dn - s * de, node[:, 1] + s * dn + c * de, heading], axis=1)
    return out


@dataclass(frozen=True, slots=True)
class Result:
    """What :func:`smooth` gives, with its timing (s)."""

    graph: Graph
    initial_error: float
    values: gtsam.Values
    times: np.ndarray
    offsets: np.ndarray
    covariances: np.ndarray
    messages: int
    seconds: dict[str, float]
    tracks: dict[str, np.ndarray] = field(default_factory=dict)


def smooth(path: Path, settings: Settings) -> Result:
    """Read, build, solve and the corrections' covariance (pair) or the tracks (fleet), each timed."""
    started = time.perf_counter()
    log = read_bag(path)
    read = time.perf_counter()
    g = build(log, settings)
    built = time.perf_counter()
    values = solve(g.factors, g.initial)
    solved = time.perf_counter()
    empty = (np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2, 2)))
    times, offsets, covs = corrections(g, values) if settings.pair is not None else empty
    covered = time.perf_counter()
    smoothed = tracks(log, g, values) if settings.pair is None else {}
    done = time.perf_counter()
    seconds = {"read_s": read - started, "build_s": built - read, "solve_s": solved - built,
               "covariance_s": covered - solved, "tracks_s": done - covered, "wall_s": done - started}  # fmt: skip
    return Result(g, g.factors.error(g.initial), values, times, offsets, covs, log.messages, seconds, smoothed)

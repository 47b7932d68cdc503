"""PyFG graphs to coopnav's records and back.

Frames: PyFG's plane is coopnav's horizontal NED plane, unchanged: ``x`` is
north, ``y`` is east and ``theta`` (from ``x`` toward ``y``) is the heading
(from north toward east). That is a rotation-preserving identity (no axis is
flipped), so SE(2) composition means the same in both. PyFG is planar: depth
is written nowhere and read as 0.

Graph to records (:func:`graph_to_records`): robot ``A``'s vertices are
``GroundTruth`` of vehicle ``"A"`` (the benchmarks store truth there); its DR
(``NavSample``) starts at its first pose's prior, or without one at its first
vertex, and composes its odometry edges (``EDGE_SE2`` ``Ai -> Ai+1``), at the
vertices' times; the speed is the step's length over its duration. A range to
landmark ``L3`` is a range to beacon ``"L3"``. What coopnav has no record for
(loop closures, ``EDGE_SE2_XY``, landmark positions and priors) is counted in
the returned notes, never dropped unsaid; a reader that holds the landmark
priors as fixed beacons (:mod:`coopnav.io.formats.pyfg_log`) says so.

Records to graph (:func:`records_to_graph`): each vehicle with DR becomes a
robot (``A``, ``B``, ... by sorted name), one pose per DR sample, joined by the
relative poses between successive samples; its first pose gets a prior at the
DR start. Vertices hold the truth at the pose's time (interpolated), or the DR
pose where the log has no truth then (counted). A range is attached to each
vehicle's pose nearest in time; a beacon (a range end without DR) becomes a
landmark and needs a known position, which its ``VERTEX_XY`` holds and its
``VERTEX_XY:PRIOR`` (at its first range's time, with the beacon's sigma)
constrains. The edges' and start priors' covariances are the given
:class:`~.pyfg_steps.EdgeNoise`'s.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from coopnav.errors import ConfigError, LogFormatError
from coopnav.frames import wrap_scalar
from coopnav.io.bags.beacons import DEFAULT_SURVEY_SIGMA_M
from coopnav.io.formats.pyfg_graph import (
    LANDMARK_LETTER,
    ROBOT_LETTERS,
    LandmarkPrior,
    LandmarkVertex,
    PoseEdge,
    PosePrior,
    PoseVertex,
    PyfgGraph,
    RangeEdge,
    is_landmark,
)
from coopnav.io.formats.pyfg_steps import EdgeNoise, Pose, compose, relative
from coopnav.io.screen import record_time
from coopnav.messages import GroundTruth, Message, NavSample, Point2, RangeMeasurement
from coopnav.validate import positive


def _chain(graph: PyfgGraph, robot: str) -> list[PoseVertex]:
    poses = sorted((p for p in graph.poses if p.name[0] == robot), key=lambda p: int(p.name[1:]))
    first = int(poses[0].name[1:])
    for k, p in enumerate(poses):
        if int(p.name[1:]) != first + k:
            raise LogFormatError(
                f"robot {robot}'s poses skip {robot}{first + k} (next is {p.name}); a chain needs every pose"
            )
    return poses


def _dead_reckoning(graph: PyfgGraph, robot: str, poses: Sequence[PoseVertex]) -> list[NavSample]:
    odometry: dict[str, PoseEdge] = {}
    for e in graph.pose_edges:
        if e.is_odometry and e.base[0] == robot and odometry.setdefault(e.base, e) is not e:
            raise LogFormatError(f"two EDGE_SE2 {e.base} {e.to}: robot {robot}'s odometry is given twice; keep one")
    prior = next((p for p in graph.pose_priors if p.name == poses[0].name), None)
    pose: Pose = (prior.x, prior.y, prior.theta) if prior else (poses[0].x, poses[0].y, poses[0].theta)
    out = [NavSample(poses[0].t, robot, pose[0], pose[1], 0.0, pose[2], 0.0)]
    for before, after in itertools.pairwise(poses):
        edge = odometry.get(before.name)
        if edge is None:
            raise LogFormatError(
                f"no EDGE_SE2 {before.name} {after.name}: robot {robot}'s odometry chain is broken there; add the edge"
            )
        nxt = compose(pose, (edge.dx, edge.dy, edge.dtheta))
        dt = after.t - before.t
        speed = math.hypot(nxt[0] - pose[0], nxt[1] - pose[1]) / dt if dt > 0.0 else 0.0
        out.append(NavSample(after.t, robot, nxt[0], nxt[1], 0.0, nxt[2], speed))
        pose = nxt
    return out


def _range_end(name: str) -> str:
    return name if is_landmark(name) else name[0]


def graph_to_records(graph: PyfgGraph, *, fixed_landmarks: bool = False) -> tuple[list[Message], list[str]]:
    """The coopnav records a graph holds (see the module docstring for the mapping).

    Args:
        graph: The graph.
        fixed_landmarks: Whether the caller takes the landmark priors as fixed beacons
            (:func:`~coopnav.io.formats.pyfg_log.landmark_fixes`), so they are not listed as unconverted.

    Returns:
        The records in time order, and notes on what had no record (one line each).

    Raises:
        LogFormatError: If a robot's chain skips a pose or lacks an odometry edge.
    """
    records: list[Message] = []
    starts: set[str] = set()  # each robot's first pose
    for robot in graph.robots():
        poses = _chain(graph, robot)
        starts.add(poses[0].name)
        records += [GroundTruth(p.t, robot, p.x, p.y, 0.0, p.theta) for p in poses]
        records += _dead_reckoning(graph, robot, poses)
    skipped: Counter[str] = Counter()
    for r in graph.ranges:
        src, dst = _range_end(r.a), _range_end(r.b)
        if src == dst or (is_landmark(r.a) and is_landmark(r.b)):
            skipped["EDGE_RANGE within one robot or between landmarks"] += 1
            continue
        records.append(RangeMeasurement(r.t, src, dst, r.distance, math.sqrt(r.variance)))
    skipped["loop closures (EDGE_SE2 between non-successive poses)"] = sum(not e.is_odometry for e in graph.pose_edges)
    skipped["VERTEX_SE2:PRIOR on a pose other than a robot's first"] = sum(
        p.name not in starts for p in graph.pose_priors
    )
    skipped["EDGE_SE2_XY"] = len(graph.landmark_edges)
    skipped["landmark positions (VERTEX_XY)"] = len(graph.landmarks)
    skipped["VERTEX_XY:PRIOR"] = 0 if fixed_landmarks else len(graph.landmark_priors)
    notes = [f"{n} {what} have no coopnav record; not converted" for what, n in skipped.items() if n]
    records.sort(key=record_time)  # stable: truth before DR at one time, as built
    return records, notes


def _truth_at(truth: Sequence[GroundTruth], times: Sequence[float]) -> list[Pose | None]:
    """The truth at each time, interpolated linearly (heading unwrapped), or ``None`` outside its span.

    One vectorised pass per vehicle: a log has tens of thousands of DR samples.
    """
    if not truth:
        return [None] * len(times)
    at = np.asarray(times, dtype=np.float64)
    known = np.array([g.t for g in truth])
    north = np.interp(at, known, [g.north for g in truth])
    east = np.interp(at, known, [g.east for g in truth])
    heading = np.interp(at, known, np.unwrap([g.heading for g in truth]))
    inside = (at >= known[0]) & (at <= known[-1])
    return [
        (float(n), float(e), wrap_scalar(float(h))) if ok else None
        for n, e, h, ok in zip(north, east, heading, inside, strict=True)
    ]


def _robots(vehicles: Sequence[str]) -> dict[str, str]:
    if len(vehicles) > len(ROBOT_LETTERS):
        raise ConfigError(
            f"the log has {len(vehicles)} vehicles with DR; PyFG names at most {len(ROBOT_LETTERS)} "
            "robots (A-Z without L); convert fewer vehicles"
        )
    return dict(zip(vehicles, ROBOT_LETTERS, strict=False))


def records_to_graph(
    records: Iterable[Message], noise: EdgeNoise, beacons: Mapping[str, Point2] | None = None,
    beacon_sigmas: Mapping[str, float] | None = None,
) -> tuple[PyfgGraph, list[str]]:  # fmt: skip
    """A graph from coopnav's records (see the module docstring for the mapping).

    Args:
        records: The records (any order; types without a PyFG line are counted in the notes).
        noise: The covariance of each odometry edge and start prior.
        beacons: Beacon name to its known ``(north, east)``, for the range ends without DR.
        beacon_sigmas: Beacon name to its position's one-sigma (m, each axis; default
            :data:`~coopnav.io.bags.beacons.DEFAULT_SURVEY_SIGMA_M`,
            the topic map's), its landmark prior's.

    Returns:
        The graph, and notes: the names given to vehicles and beacons, and what was not converted.

    Raises:
        ConfigError: If there are more than 25 vehicles, or a beacon's position is not given.
    """
    all_records = list(records)
    dr: dict[str, list[NavSample]] = {}
    truth: dict[str, list[GroundTruth]] = {}
    ranges: list[RangeMeasurement] = []
    other: Counter[str] = Counter()
    for m in all_records:
        if isinstance(m, NavSample):
            dr.setdefault(m.vehicle, []).append(m)
        elif isinstance(m, GroundTruth):
            truth.setdefault(m.vehicle, []).append(m)
        elif isinstance(m, RangeMeasurement):
            ranges.append(m)
        else:
            other[type(m).__name__] += 1
    robots = _robots(sorted(dr))
    notes = [f"vehicle {v!r} is robot {r}" for v, r in robots.items()]
    poses: list[PoseVertex] = []
    priors: list[PosePrior] = []
    edges: list[PoseEdge] = []
    untrue = 0
    for vehicle, robot in robots.items():
        samples = sorted(dr[vehicle], key=lambda s: s.t)
        track = sorted(truth.get(vehicle, []), key=lambda g: g.t)
        prev: Pose | None = None
        values = _truth_at(track, [s.t for s in samples])
        for i, (s, value) in enumerate(zip(samples, values, strict=True)):
            pose: Pose = (s.north, s.east, s.heading)
            untrue += value is None
            vx, vy, vt = value or pose
            poses.append(PoseVertex(s.t, f"{robot}{i}", vx, vy, vt))
            if prev is None:
                priors.append(PosePrior(s.t, f"{robot}{i}", *pose, noise.start_covariance()))
            else:
                step = relative(prev, pose)
                cov = noise.step_covariance(step, s.t - samples[i - 1].t)
                edges.append(PoseEdge(s.t, f"{robot}{i - 1}", f"{robot}{i}", *step, cov))
            prev = pose
    for vehicle in sorted(set(truth) - set(dr)):
        notes.append(
            f"{len(truth[vehicle])} GroundTruth records of {vehicle!r}, which has no DR, have no pose; not converted"
        )
    if untrue:
        notes.append(f"{untrue} poses have no truth at their time; their VERTEX_SE2 holds the DR pose")
    landmarks, range_edges = _ranges(ranges, dr, robots, beacons or {})
    notes += [f"beacon {lm.name!r} is landmark {key}" for key, lm in landmarks.items()]
    notes += [f"{n} {kind} records have no PyFG line; not converted" for kind, n in sorted(other.items())]
    graph = PyfgGraph(
        poses=tuple(poses),
        landmarks=tuple(LandmarkVertex(key, lm.x, lm.y) for key, lm in landmarks.items()),
        pose_priors=tuple(priors),
        landmark_priors=_landmark_priors(landmarks, ranges, beacon_sigmas or {}),
        pose_edges=tuple(edges),
        ranges=tuple(range_edges),
    )
    return graph, notes


def _landmark_priors(
    landmarks: Mapping[str, LandmarkVertex], ranges: Sequence[RangeMeasurement], sigmas: Mapping[str, float]
) -> tuple[LandmarkPrior, ...]:
    """Each landmark's prior: at its beacon's position, from its first range's time, with its sigma."""
    first: dict[str, float] = {}
    for r in sorted(ranges, key=lambda r: r.t):
        for end in (r.src, r.dst):
            first.setdefault(end, r.t)
    fixes: list[LandmarkPrior] = []
    for key, lm in landmarks.items():
        sigma = positive(f"beacon {lm.name!r} sigma", sigmas.get(lm.name, DEFAULT_SURVEY_SIGMA_M), "m")
        fixes.append(LandmarkPrior(first[lm.name], key, lm.x, lm.y, (sigma**2, 0.0, sigma**2)))
    return tuple(fixes)


def _ranges(
    ranges: Sequence[RangeMeasurement], dr: Mapping[str, Sequence[NavSample]], robots: Mapping[str, str],
    beacons: Mapping[str, Point2],
) -> tuple[dict[str, LandmarkVertex], list[RangeEdge]]:  # fmt: skip
    """The landmarks (by key, holding the beacon's name) and the range edges."""
    ends = sorted({n for r in ranges for n in (r.src, r.dst) if n not in robots})
    landmarks: dict[str, LandmarkVertex] = {}
    for k, name in enumerate(ends):
        if name not in beacons:
            raise ConfigError(
                f"beacon {name!r} (a range end without DR) has no known position; give --beacon {name}=NORTH,EAST "
                f"or a [beacons.{name}] table in the log's topic map"
            )
        landmarks[f"{LANDMARK_LETTER}{k}"] = LandmarkVertex(name, *beacons[name])
    keys = {lm.name: key for key, lm in landmarks.items()}
    times = {v: np.array(sorted(s.t for s in samples)) for v, samples in dr.items()}

    def key(name: str, t: float) -> str:
        if name in keys:
            return keys[name]
        ts = times[name]
        i = int(np.clip(np.searchsorted(ts, t), 1, max(len(ts) - 1, 1)))
        nearest = i - 1 if len(ts) == 1 or t - ts[i - 1] <= ts[i] - t else i
        return f"{robots[name]}{nearest}"

    edges = [RangeEdge(r.t, key(r.src, r.t), key(r.dst, r.t), r.range_m, r.sigma_m**2) for r in ranges]
    return landmarks, edges

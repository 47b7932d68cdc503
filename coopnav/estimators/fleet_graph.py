"""A factor graph of any number of vehicles, fixed beacons and the ranges between them.

Vehicles are known by name, never by role: every vehicle whose DR
(:class:`~coopnav.messages.NavSample`) arrives gets a chain of ``Pose2`` nodes
(``x = north, y = east, theta = heading``). Keyframes: a node at its DR origin
and one at the time of every range it takes part in (ranges at one time share
it), and nowhere else, so the graph grows with the ranges, not the DR rate.
Consecutive nodes are tied by ``BetweenFactorPose2`` from the DR increment in
the body frame, with noise that grows with the distance (and, for heading,
with time) as :func:`~coopnav.estimators.graph_parts.odometry_noise` says. Each
origin has a loose prior: position, and heading, which carries a constant
compass bias (it only turns the whole DR track about its origin).

Beacons are fixed nodes: ``Point2`` variables pinned by a tight prior at their
known positions. A range joins a vehicle's node to a beacon, or two vehicles'
nodes at its time, projected to the horizontal with the known depth
difference, with an optional robust kernel. Optional unknowns: a range bias per
link (GTSAM's built-in ``RangeFactorWithTransformBias2D`` to a beacon) and a
range scale error common to all links (a Python custom factor: nothing built-in
fits). With a bias or scale the depth projection is applied to the measured
range, which is exact only with no depth difference.

Two vehicles with a range between them are just a fleet: this is the graph of
:mod:`coopnav.estimators.factor_graph` with the pair's names.

Modes: ``batch`` (Levenberg-Marquardt over everything, started from the
incremental solution), ``isam2``, ``fixed-lag`` (nodes older than the lag are
marginalised; origins, every chain's newest node, beacons and the range
unknowns stay in the window).
"""

from __future__ import annotations

import logging
import math
from collections import Counter, deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.fleet_parts import (
    FleetGraphConfig,
    FleetSolution,
    Trajectory,
    custom_range_factor,
    link_name,
)
from coopnav.estimators.graph_parts import incremental_smoother, odometry_noise, pose_of, range_noise, tight_lm
from coopnav.estimators.track import DrPose, DrTrack
from coopnav.frames import FloatArray, wrap_angle
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.models import horizontal_range

__all__ = ["FleetGraph", "FleetGraphConfig", "FleetSolution", "Trajectory"]

_LOG = logging.getLogger(__name__)
#: Node keys: the vehicle's index in the high bits of the symbol index, the node's in the low 32.
_NODE_BITS = 32
#: The first updates move the solution far: each gets this many extra relinearising steps.
_WARMUP_UPDATES = 10
_EXTRA_ITERATIONS = 1


@dataclass(slots=True)
class _Chain:
    """One vehicle's keyframes: keys, times and the DR poses they were made from."""

    index: int
    keys: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    dr: list[DrPose] = field(default_factory=list)

    def key(self, i: int) -> int:
        return int(gtsam.symbol("x", (self.index << _NODE_BITS) | i))


class FleetGraph:
    """The fleet factor graph (see the module docstring).

    Attributes:
        config: Its settings.
        tracks: Each vehicle's DR track.
        ranges_used: Ranges in the graph.
        late_ranges: Ranges dropped because a later one had already joined a vehicle's chain.
        early_ranges: Ranges dropped for being older than a vehicle's DR origin.
        ignored: Messages not used, by kind.
    """

    def __init__(self, config: FleetGraphConfig | None = None) -> None:
        """Create an empty graph.

        Args:
            config: Settings (defaults if not given).
        """
        self.config = config or FleetGraphConfig()
        self.tracks: dict[str, DrTrack] = {}
        self.ranges_used = self.late_ranges = self.early_ranges = 0
        self.ignored: Counter[str] = Counter()
        self._pending: list[RangeMeasurement] = []
        self._chains: dict[str, _Chain] = {}
        self._static_keys: dict[str, int] = {}  # beacons, biases, scale: name -> key
        self._graph = gtsam.NonlinearFactorGraph()  # everything (batch solves, marginals)
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps: dict[int, float] = {}
        self._stamp_of: dict[int, float] = {}
        self._window: deque[tuple[float, int]] = deque()
        self._latest = -math.inf  # the newest time stamped: the fixed-lag smoother's "now"
        self._retired: dict[int, Any] = {}  # fixed-lag: each marginalised node's last estimate
        self._since_update = 0
        self._updates = 0
        self._estimate: gtsam.Values | None = None
        self._smoother: Any = incremental_smoother(self.config.mode, self.config.factorization, self.config.lag_s)

    # --- input ------------------------------------------------------------------------------
    @property
    def vehicles(self) -> tuple[str, ...]:
        """Vehicles with DR, in order of arrival."""
        return tuple(self.tracks)

    @property
    def keyframes(self) -> int:
        """Pose nodes in the graph, every vehicle's."""
        return sum(len(c.keys) for c in self._chains.values())

    def has_keyframes(self, vehicle: str) -> bool:
        """Whether the vehicle has a chain of nodes (it took part in a range)."""
        return vehicle in self._chains

    @property
    def pending(self) -> int:
        """Ranges waiting for DR to reach their time (or for a vehicle never seen)."""
        return len(self._pending)

    def add(self, msg: Message) -> None:
        """Take one message: DR samples and ranges are used, the rest counted in ``ignored``.

        Args:
            msg: Any record of the stream.
        """
        if isinstance(msg, NavSample):
            self.add_pose(msg.vehicle, DrPose.of(msg))
        elif isinstance(msg, RangeMeasurement):
            self.add_range(msg)
        else:
            self.ignored[type(msg).__name__] += 1

    def add_pose(self, vehicle: str, pose: DrPose) -> None:
        """Add one DR pose of a vehicle (from its own DR, or from its status reports).

        Args:
            vehicle: The vehicle.
            pose: Its DR pose.

        Raises:
            EstimatorError: If the name is a beacon's.
        """
        if vehicle in self.config.beacons:
            raise EstimatorError(f"{vehicle!r} is a fixed beacon and cannot have DR; rename one of them")
        self.tracks.setdefault(vehicle, DrTrack(vehicle)).add(pose)
        if self._pending:
            self._take_ready()

    def add_range(self, rng: RangeMeasurement) -> None:
        """Add a range; it joins the graph once every vehicle end's DR covers its time.

        Args:
            rng: A range between two vehicles or a vehicle and a beacon.
        """
        if rng.src in self.config.beacons and rng.dst in self.config.beacons:
            self.ignored["RangeMeasurement (beacon to beacon)"] += 1
            return
        self._pending.append(rng)
        self._take_ready()

    def _state(self, rng: RangeMeasurement) -> str:
        """``ready``, ``wait`` (a vehicle's DR has not reached it) or ``unknown`` (a vehicle without DR)."""
        state = "ready"
        for end in (rng.src, rng.dst):
            if end in self.config.beacons:
                continue
            track = self.tracks.get(end)
            if track is None:
                state = "unknown"
            elif track.last_t < rng.t:
                return "wait"
        return state

    def _take_ready(self) -> None:
        """Add the pending ranges whose ends are covered, in time order, stopping at one that waits."""
        self._pending.sort(key=lambda r: r.t)
        keep: list[RangeMeasurement] = []
        for i, rng in enumerate(self._pending):
            state = self._state(rng)
            if state == "wait":
                keep.extend(self._pending[i:])
                break
            if state == "unknown":
                keep.append(rng)
                continue
            self._add_range_factor(rng)
        self._pending = keep
        if self._since_update >= self.config.update_every:
            self._update()

    # --- construction -----------------------------------------------------------------------
    def _stamp(self, key: int, t: float) -> None:
        self._latest = max(self._latest, t)
        self._new_stamps[key] = t
        self._stamp_of[key] = t
        self._window.append((t, key))

    def _insert(self, key: int, value: Any, t: float) -> None:
        self._new_values.insert(key, value)
        self._stamp(key, t)

    def _add_factor(self, factor: Any) -> None:
        self._new_graph.add(factor)
        self._graph.add(factor)

    def _current(self, key: int) -> Any:
        """A pose's newest estimate: not yet solved, in the solver, or retired from its window."""
        if self._new_values.exists(key):
            return self._new_values.atPose2(key)
        if key in self._retired:
            return self._retired[key]
        return self._smoother.calculateEstimatePose2(key)

    def _chain(self, vehicle: str) -> _Chain:
        chain = self._chains.get(vehicle)
        if chain is None:
            chain = self._chains[vehicle] = _Chain(len(self._chains))
            origin = self.tracks[vehicle].origin
            key = chain.key(0)
            chain.keys.append(key)
            chain.times.append(origin.t)
            chain.dr.append(origin)
            self._insert(key, pose_of(origin), origin.t)
            noise = gtsam.noiseModel.Diagonal.Sigmas(self.config.origin_sigmas())
            self._add_factor(gtsam.PriorFactorPose2(key, pose_of(origin), noise))
        return chain

    def _node(self, vehicle: str, t: float) -> int:
        """The key of the vehicle's keyframe at ``t`` (made, with its odometry factor, if new)."""
        chain, track = self._chain(vehicle), self.tracks[vehicle]
        if t == chain.times[-1]:
            return chain.keys[-1]
        prev_dr, prev_key = chain.dr[-1], chain.keys[-1]
        dr = track.at(t)
        between = pose_of(prev_dr).between(pose_of(dr))
        key = chain.key(len(chain.keys))
        # Start from the current estimate of the node before (not raw DR), so the
        # linearisation point follows the solution as the drift grows.
        self._insert(key, self._current(prev_key).compose(between), t)
        chain.keys.append(key)
        chain.times.append(t)
        chain.dr.append(dr)
        noise = odometry_noise(self.config, track, prev_dr.t, t)
        self._add_factor(gtsam.BetweenFactorPose2(prev_key, key, between, noise))
        return key

    def _static(self, name: str, t: float) -> int:
        """The key of a beacon, a link's bias or the scale (made, with its prior, if new)."""
        if name in self._static_keys:
            return self._static_keys[name]
        key = int(gtsam.symbol("s", len(self._static_keys)))
        self._static_keys[name] = key
        cfg = self.config
        if name in cfg.beacons:
            where = np.array(cfg.beacons[name][:2], dtype=np.float64)  # a Point2
            self._insert(key, where, t)
            noise = gtsam.noiseModel.Isotropic.Sigma(2, cfg.beacon_sigma_m)
            self._add_factor(gtsam.PriorFactorPoint2(key, where, noise))
        else:
            sigma = cfg.range_scale_sigma if name == _SCALE else cfg.range_bias_sigma_m
            self._insert(key, 0.0, t)
            self._add_factor(gtsam.PriorFactorDouble(key, 0.0, gtsam.noiseModel.Isotropic.Sigma(1, sigma)))
        return key

    def _add_range_factor(self, rng: RangeMeasurement) -> None:
        cfg = self.config
        a, b = (rng.dst, rng.src) if rng.src in cfg.beacons else (rng.src, rng.dst)
        ends = [a] if b in cfg.beacons else [a, b]
        if any(rng.t < self.tracks[v].origin.t for v in ends):
            self.early_ranges += 1
            return
        if any(v in self._chains and rng.t < self._chains[v].times[-1] for v in ends):
            if self.late_ranges == 0:
                _LOG.warning("range %s-%s at t=%.3f s is older than a node already made; dropped (counted)",
                             rng.src, rng.dst, rng.t)  # fmt: skip
            self.late_ranges += 1
            return
        key_a = self._node(a, rng.t)
        depth_a = self.tracks[a].at(rng.t).depth
        if b in cfg.beacons:
            key_b, dz = self._static(b, rng.t), depth_a - cfg.beacon_depth(b)
        else:
            key_b, dz = self._node(b, rng.t), depth_a - self.tracks[b].at(rng.t).depth
        z = float(horizontal_range(rng.range_m, dz).range_m)
        noise = range_noise(cfg.range_sigma_m or rng.sigma_m, cfg.robust, cfg.robust_k)
        bias = self._static(link_name(a, b), rng.t) if cfg.range_bias else None
        scale = self._static(_SCALE, rng.t) if cfg.range_scale else None
        if scale is None and bias is None:
            factor: Any = (gtsam.RangeFactor2D if b in cfg.beacons else gtsam.RangeFactorPose2)(key_a, key_b, z, noise)
        elif scale is None and bias is not None and b in cfg.beacons:
            factor = gtsam.RangeFactorWithTransformBias2D(key_a, key_b, bias, z, noise, gtsam.Pose2())
        else:
            factor = custom_range_factor(noise, key_a, key_b, b not in cfg.beacons, z, bias, scale)
        self._add_factor(factor)
        self.ranges_used += 1
        self._since_update += 1

    # --- solving ----------------------------------------------------------------------------
    def _update(self, *, force: bool = False) -> None:
        """Hand the new factors to the incremental solver (after the warm-up batch, if any).

        Args:
            force: Update even if the warm-up batch is not yet full.
        """
        if self._new_graph.size() == 0:
            return
        first = self._updates == 0
        if first and not force and self.ranges_used < self.config.warmup_ranges:
            return
        values = self._new_values
        if first and self.config.warmup_ranges:
            values = gtsam.LevenbergMarquardtOptimizer(self._new_graph, values, tight_lm()).optimize()
        if self.config.mode == "fixed-lag":
            # "now" is the newest stamp ever, not of this update: a range between existing
            # nodes brings no new stamp.
            now = self._latest
            keep = [*self._static_keys.values(), *(k for c in self._chains.values() for k in (c.keys[0], c.keys[-1]))]
            for key in keep:
                self._stamp(key, now)
            self._retire(now - self.config.lag_s)
            self._smoother.update(self._new_graph, values, self._new_stamps)
        else:
            self._smoother.update(self._new_graph, values)
        self._updates += 1
        if self._updates <= _WARMUP_UPDATES:
            for _ in range(_EXTRA_ITERATIONS):
                self._iterate()
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps = {}
        self._since_update = 0
        self._estimate = None

    def _retire(self, oldest: float) -> None:
        """Keep the last estimate of every pose the fixed-lag smoother is about to marginalise."""
        leaving = []
        while self._window and self._window[0][0] < oldest:
            stamp, key = self._window.popleft()
            # Only a key's newest stamp counts: origins and chain ends are re-stamped every update.
            if self._stamp_of.get(key) == stamp and not self._new_values.exists(key):
                leaving.append(key)
        if leaving:
            values = self._smoother.calculateEstimate()
            self._retired.update((k, values.atPose2(k)) for k in leaving if values.exists(k))

    def _iterate(self) -> None:
        if self.config.mode == "fixed-lag":
            self._smoother.update()
        else:
            self._smoother.update(gtsam.NonlinearFactorGraph(), gtsam.Values(), force_relinearize=True)

    def flush(self) -> None:
        """Hand everything gathered to the solver now (the warm-up batch too, if not yet full)."""
        self._update(force=True)

    def finalize(self) -> None:
        """Polish the incremental estimate to its graph's minimum (for the end of a log).

        iSAM2 relinearises only what moved past its threshold, so robust weights can
        lag; Levenberg-Marquardt on the solver's own factors (the fixed-lag window
        with its marginal factors) from the incremental estimate finds the minimum.
        """
        self.flush()
        if self._updates == 0 or self.config.mode == "batch":
            return
        graph = self._smoother.getFactors() if self.config.mode == "fixed-lag" else self._smoother.getFactorsUnsafe()
        start = self._smoother.calculateEstimate()
        self._estimate = gtsam.LevenbergMarquardtOptimizer(graph, start, tight_lm()).optimize()

    def solution(self) -> gtsam.Values:
        """The current estimate of every variable in the solver (batch: LM over the whole graph)."""
        if self._estimate is not None and self._new_graph.size() == 0:
            return self._estimate
        self.flush()
        if self._updates == 0:
            return gtsam.Values()
        estimate = self._smoother.calculateEstimate()
        if self.config.mode == "batch":
            estimate = gtsam.LevenbergMarquardtOptimizer(self._graph, estimate, tight_lm()).optimize()
        self._estimate = estimate
        return self._estimate

    def graph(self) -> gtsam.NonlinearFactorGraph:
        """Every factor added so far (the fixed-lag smoother itself keeps only its window)."""
        return self._graph

    # --- output -----------------------------------------------------------------------------
    def _node_pose(self, values: gtsam.Values, key: int) -> Any:
        if values.exists(key):
            return values.atPose2(key)
        if key in self._retired:
            return self._retired[key]
        raise EstimatorError(f"node {gtsam.DefaultKeyFormatter(key)} has no estimate; call after a range")

    def trajectory(self, vehicle: str, times: Sequence[float] | FloatArray | None = None) -> Trajectory:
        """A vehicle's smoothed track, at its keyframes or at any times.

        Between keyframes (and after the last) the estimate is carried by the DR
        increment from the keyframe before: ``pose_k (+) (dr_k (-) dr(t))``; before
        the first range, that keyframe is the origin.

        Args:
            vehicle: The vehicle.
            times: Times (s); default: its keyframe times.

        Returns:
            The track.

        Raises:
            EstimatorError: If the vehicle has no keyframes yet.
        """
        values = self.solution()
        chain = self._chains.get(vehicle)
        if chain is None or not self._updates:
            raise EstimatorError(f"{vehicle!r} has no keyframes yet; it needs DR and a range first")
        poses = [self._node_pose(values, k) for k in chain.keys]
        if times is None:
            t = np.asarray(chain.times)
            xyz = np.array([[p.x(), p.y(), p.theta()] for p in poses])
            return Trajectory(vehicle, t, xyz[:, 0], xyz[:, 1], wrap_angle(xyz[:, 2]))
        t = np.asarray(times, dtype=np.float64)
        idx = np.maximum(np.searchsorted(np.asarray(chain.times), t, side="right") - 1, 0)
        track = self.tracks[vehicle]
        at = np.array([(p.north, p.east, p.heading) for p in map(track.at, t.tolist())]).reshape(-1, 3)
        key = np.array([(p.x(), p.y(), p.theta()) for p in poses])[idx]
        key_dr = np.array([(p.north, p.east, p.heading) for p in chain.dr])[idx]
        # pose_k (+) (dr_k (-) dr(t)) for every time at once (a whole log's DR samples): the DR
        # step turned into keyframe k's body frame, then out by its smoothed heading.
        dn, de = at[:, 0] - key_dr[:, 0], at[:, 1] - key_dr[:, 1]
        turn = key[:, 2] - key_dr[:, 2]
        c, s = np.cos(turn), np.sin(turn)
        north, east = key[:, 0] + c * dn - s * de, key[:, 1] + s * dn + c * de
        return Trajectory(vehicle, t, north, east, wrap_angle(key[:, 2] + at[:, 2] - key_dr[:, 2]))

    def result(self) -> FleetSolution:
        """Every vehicle's track at its keyframes and the range unknowns."""
        values = self.solution()
        trajectories = {v: self.trajectory(v) for v in self._chains}
        biases = {n: values.atDouble(k) for n, k in self._static_keys.items()
                  if n not in self.config.beacons and n != _SCALE and values.exists(k)}  # fmt: skip
        scale_key = self._static_keys.get(_SCALE)
        scale = values.atDouble(scale_key) if scale_key is not None and values.exists(scale_key) else None
        return FleetSolution(trajectories, biases, scale)

    def _marginal(self, key: int) -> FloatArray:
        if self.config.mode == "batch":
            return np.asarray(gtsam.Marginals(self._graph, self.solution()).marginalCovariance(key))
        isam = self._smoother.getISAM2() if self.config.mode == "fixed-lag" else self._smoother
        if not self.solution().exists(key):
            raise EstimatorError(f"{gtsam.DefaultKeyFormatter(key)} left the fixed-lag window; use mode='batch'")
        return np.asarray(isam.marginalCovariance(key))

    def pose_covariance(self, vehicle: str, t: float) -> FloatArray:
        """Marginal covariance of the vehicle's keyframe at or before ``t`` (on request: it costs).

        Args:
            vehicle: The vehicle.
            t: Time (s).

        Returns:
            3x3, in GTSAM's ``Pose2`` tangent: body-frame position (m), heading (rad).
        """
        self.solution()
        chain = self._chains[vehicle]
        i = max(int(np.searchsorted(np.asarray(chain.times), t, side="right")) - 1, 0)
        return self._marginal(chain.keys[i])

    def unknown_sigmas(self) -> dict[str, float]:
        """One-sigma of each range unknown: link biases (m) and ``"range_scale"``."""
        self.solution()
        return {n: float(np.sqrt(self._marginal(k)[0, 0])) for n, k in self._static_keys.items()
                if n not in self.config.beacons}  # fmt: skip


#: The name of the common range-scale unknown among the static keys.
_SCALE = "range_scale"

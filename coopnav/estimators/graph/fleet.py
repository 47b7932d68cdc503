"""Any number of vehicles, fixed beacons and the ranges between them: the core with every chain.

Vehicles are known by name, never by role: every vehicle whose DR
(:class:`~coopnav.messages.NavSample`, or its status reports while none of
its DR is logged) arrives gets a track, and a chain once it takes part in a
range. A range joins a vehicle's node to a beacon, or two vehicles' nodes at
its time, projected to the horizontal with the known depth difference. With
a bias or scale unknown the projection is applied to the measured range,
which is exact only with no depth difference.

As an :class:`~coopnav.estimators.protocol.Estimator` it gives the
correction of ``config.pair`` (the LV's error minus the FV's); its own
outputs are every vehicle's track (:meth:`FleetGraph.trajectory`), the
range unknowns (:meth:`FleetGraph.result`) and each vehicle's odometry scale
error (:meth:`FleetGraph.odometry_scales`). With ``calibrate="auto"`` (the default)
and fixed beacons its batch calibrates the noise models and the odometry scales on the
log at its end, as the pair batch does (:mod:`~coopnav.estimators.graph.calibrate`,
:attr:`FleetGraph.calibration`; why only with beacons: :attr:`FleetGraph.calibrates`).
Otherwise, with ``scale_unknown="auto"``, its
incremental modes carry each vehicle's scale as an unknown
(:mod:`~coopnav.estimators.graph.scaled_odometry`) and its batch finds them at its
end in one joint solve and takes them as its own (:meth:`FleetGraph.finalize`,
:mod:`~coopnav.estimators.graph.batch_scales`): every mode solves one problem, not
the batch one with the scales held at ``odometry_scale``.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.batch_scales import joint_scales
from coopnav.estimators.graph.calibrate import Calibration, calibrate
from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.indeterminate import indeterminate_is_estimator_error
from coopnav.estimators.graph.keys import SCALE, Chain, is_scale
from coopnav.estimators.graph.pending import PendingRanges
from coopnav.estimators.graph.relative import relative_estimate
from coopnav.estimators.graph.solvers import BatchSolver
from coopnav.estimators.inputs import VehicleTracks
from coopnav.estimators.protocol import Pair
from coopnav.frames import FloatArray, carried, wrap_angle
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.models import horizontal_range
from coopnav.trajectory import Trajectory


@dataclass(frozen=True, slots=True)
class FleetSolution:
    """The fleet graph's estimate.

    Attributes:
        trajectories: Vehicle -> its track at its keyframes.
        biases_m: Link (``"a~b"``, names sorted) -> estimated range bias (m; empty without ``ranges.bias``).
        range_scale: The estimated common range scale error (``None`` without a common scale).
        link_scales: Link -> its own estimated range scale error (``ranges.scale="link"`` or
            ``ranges.scale_links``; empty without).
    """

    trajectories: Mapping[str, Trajectory]
    biases_m: Mapping[str, float]
    range_scale: float | None
    link_scales: Mapping[str, float] = field(default_factory=dict)


class FleetGraph:
    """The fleet factor graph (see the module docstring).

    Attributes:
        config: Its settings.
        tracks: Each vehicle's DR track.
        unused: Messages and ranges not used, by reason.
    """

    def __init__(self, config: GraphConfig | None = None) -> None:
        """Create an empty graph.

        Args:
            config: Settings (defaults if not given).
        """
        self.config = config or GraphConfig()
        self.tracks = VehicleTracks()
        self.unused: Counter[str] = Counter()
        self._pending = PendingRanges(self.config.beacons)
        self._core = PoseGraph(self.config)
        #: The config as given (the batch's scale priors are about its scales) and the batch's found scales.
        self._stated = self.config
        self._batch_scales: dict[str, tuple[float, float]] = {}
        #: The batch's calibration (``calibrate="auto"``), once finalised.
        self.calibration: Calibration | None = None
        self.smoothed = self._core.solver.smoothed

    @property
    def core(self) -> PoseGraph:
        """The pose-graph core (node-level values, factors; what calibration re-noises)."""
        return self._core

    def renoise(self, config: GraphConfig) -> None:
        """Batch: take another config's noise models and scales (a calibrated one) without re-reading the log."""
        self.config = config
        self._core.renoise(config)

    # --- input ------------------------------------------------------------------------------
    @property
    def ranges_used(self) -> int:
        """Ranges in the graph."""
        return self._core.ranges_used

    @property
    def vehicles(self) -> tuple[str, ...]:
        """Vehicles with DR, in order of arrival."""
        return tuple(self.tracks)

    @property
    def keyframes(self) -> int:
        """Pose nodes in the graph, every vehicle's."""
        return sum(len(c.keys) for c in self._core.chains.values())

    def has_keyframes(self, vehicle: str) -> bool:
        """Whether the vehicle has a chain of nodes (it took part in a range)."""
        return vehicle in self._core.chains

    @property
    def pending(self) -> int:
        """Ranges waiting for DR to reach their time (or for a vehicle never seen)."""
        return len(self._pending)

    @indeterminate_is_estimator_error
    def add(self, msg: Message) -> bool:
        """Take one message: DR samples, status reports (as DR where none is logged) and ranges.

        Args:
            msg: Any record of the stream.

        Returns:
            Whether it is used (a range waiting for DR counts); others are counted in ``unused``.

        Raises:
            EstimatorError: If a beacon's name has DR.
        """
        if isinstance(msg, RangeMeasurement):
            return self.add_range(msg)
        if not isinstance(msg, NavSample | StatusReport):
            self.unused[type(msg).__name__] += 1
            return False
        if msg.vehicle in self.config.beacons:
            raise EstimatorError(f"{msg.vehicle!r} is a fixed beacon and cannot have DR; rename one of them")
        if isinstance(msg, NavSample):
            self.tracks.add_nav(msg)
        elif not self.tracks.add_report(msg):
            self.unused["StatusReport (DR logged)"] += 1
            return False
        if self._pending:
            self._take_ready()
        return True

    @indeterminate_is_estimator_error
    def add_range(self, rng: RangeMeasurement) -> bool:
        """Add a range; it joins the graph once every vehicle end's DR covers its time.

        Args:
            rng: A range between two vehicles or a vehicle and a beacon.

        Returns:
            Whether it is kept (used now or once DR covers it).
        """
        if rng.src in self.config.beacons and rng.dst in self.config.beacons:
            self.unused["range beacon to beacon"] += 1
            return False
        self._pending.push(rng)
        return rng not in self._take_ready()

    def _take_ready(self) -> list[RangeMeasurement]:
        """Add the pending ranges whose ends are covered, in time order, stopping at one that waits.

        Returns:
            The ranges the graph refused (counted in ``unused``).
        """
        ready = self._pending.ready(self.tracks)
        refused = [rng for rng in ready if not self._add_range_factor(rng)]
        if len(refused) < len(ready):
            self._core.flush()
            if not self.config.solver.keep_history:
                self._core.forget(self.tracks)
        return refused

    def _add_range_factor(self, rng: RangeMeasurement) -> bool:
        cfg, core = self.config, self._core
        a, b = (rng.dst, rng.src) if rng.src in cfg.beacons else (rng.src, rng.dst)
        ends = [a] if b in cfg.beacons else [a, b]
        for v in ends:
            reason = core.refusal(v, self.tracks[v], rng.t)
            if reason is not None:
                self.unused[f"range {reason}"] += 1
                return False
        if not core.chains and cfg.pair.fv not in self.tracks:
            core.gauge = a  # no FV here: the first vehicle's start is the frame
        key_a = core.node(a, self.tracks[a], rng.t, self._extra_sigma(a))
        depth_a = self.tracks[a].at(rng.t).depth
        if b in cfg.beacons:
            key_b, dz = core.static(b, rng.t), depth_a - cfg.beacon_depth(b)
        else:
            key_b = core.node(b, self.tracks[b], rng.t, self._extra_sigma(b))
            dz = depth_a - self.tracks[b].at(rng.t).depth
        z = float(horizontal_range(rng.range_m, dz).range_m)
        core.add_range((a, b), (key_a, key_b), rng.t, z, rng.sigma_m)
        return True

    def _extra_sigma(self, vehicle: str) -> float:
        """Odometry's extra sigma for a track known only from status reports."""
        return self.config.odometry.report_sigma_m if self.tracks.source(vehicle) == "report" else 0.0

    # --- solving ----------------------------------------------------------------------------
    def flush(self) -> None:
        """Hand everything gathered to the solver now (the start batch too, if not yet full)."""
        self._core.flush(force=True)

    @indeterminate_is_estimator_error
    def finalize(self) -> None:
        """Bring the solution to its graph's minimum (the end of a log).

        A batch that :attr:`calibrates` then calibrates its noise models and odometry
        scales once (:func:`~coopnav.estimators.graph.calibrate.calibrate`), takes them
        (:attr:`config`) and solves again. Another with
        ``scale_unknown="auto"`` finds every vehicle's odometry scale in one joint solve
        (:func:`~coopnav.estimators.graph.batch_scales.joint_scales`) and takes them as its
        ``odometry_scale``, its poses at that solve's minimum.
        """
        core = self._core
        if not core.chains:
            return
        core.finalize()
        if not isinstance(core.solver, BatchSolver):
            return
        if self.calibration is not None:
            return  # calibrated once: its noise and scales are held from then on
        if self.calibrates:
            self._calibrate()
            return
        if self.config.scale_unknown != "auto":
            return
        chains = {v: c.label for v, c in core.chains.items()}
        start = {v: self.config.scale_of(v) for v in chains}
        got = joint_scales(core.terms, self._stated, core.solution(), chains, start)
        self._batch_scales = dict(got.scales)
        held = {**self.config.odometry_scale, **{v: s for v, (s, _) in got.scales.items()}}
        self.renoise(dataclasses.replace(self.config, odometry_scale=held))
        core.solver.reseed(got.poses)
        core.finalize()

    @property
    def calibrates(self) -> bool:
        """Whether :meth:`finalize` calibrates: a batch with ``calibrate="auto"`` and ranges to fixed beacons.

        Without beacons nothing in a fleet log is a length standard: ranges between vehicles
        whose starts are unknown leave each one's odometry scale to its prior, and freed by the
        calibration the scales fit the noise (a 20 min, four-AUV fleet-8 log: scales of
        +-1.3 to 3.5 % at 2.6 % standard errors, aligned RMSE 0.5 -> 5.5 m). There the batch keeps the
        stated noise and finds the scales under their prior (:func:`joint_scales`).
        """
        ranged = set(self._core.static_names) & set(self.config.beacons)  # beacons with a range in the graph
        return isinstance(self._core.solver, BatchSolver) and self._stated.calibrate == "auto" and bool(ranged)

    def _calibrate(self) -> None:
        """The batch's noise models and odometry scales from its own residuals (as the pair batch's)."""
        got = calibrate(self._core)
        self.renoise(got.config)
        self._core.finalize()
        self.calibration = got
        self._batch_scales = got.odometry_scales()

    def solution(self) -> gtsam.Values:
        """The current estimate of every variable in the solver."""
        return self._core.solution()

    def graph(self) -> gtsam.NonlinearFactorGraph:
        """Every factor added so far (see :meth:`PoseGraph.factors`)."""
        return self._core.factors()

    # --- output -----------------------------------------------------------------------------
    def _chain(self, vehicle: str) -> Chain:
        """The vehicle's keyframes, with the graph solved.

        Raises:
            EstimatorError: If the vehicle has no keyframes yet.
        """
        chain = self._core.chains.get(vehicle)
        if chain is None or self.solution().size() == 0:
            raise EstimatorError(f"{vehicle!r} has no keyframes yet; it needs DR and a range first")
        return chain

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
        chain, values = self._chain(vehicle), self.solution()
        poses = [self._core.pose(values, k) for k in chain.keys]
        key = np.array([(p.x(), p.y(), p.theta()) for p in poses])
        if times is None:
            return Trajectory(vehicle, np.asarray(chain.times), key[:, 0], key[:, 1], wrap_angle(key[:, 2]))
        t = np.asarray(times, dtype=np.float64)
        idx = np.maximum(np.searchsorted(np.asarray(chain.times), t, side="right") - 1, 0)
        at = self.tracks[vehicle].poses_at(t)
        key_dr = np.array([(p.north, p.east, p.heading) for p in chain.dr])
        pose = carried(key[idx], key_dr[idx], at)
        return Trajectory(vehicle, t, pose[:, 0], pose[:, 1], pose[:, 2])

    def result(self) -> FleetSolution:
        """Every vehicle's track at its keyframes and the range unknowns."""
        trajectories = {v: self.trajectory(v) for v in self._core.chains}
        unknowns = self._core.static_values()
        biases = {n: v for n, (_, v) in unknowns.items() if not is_scale(n) and v is not None}
        links = {n.removeprefix(SCALE + "."): v for n, (_, v) in unknowns.items()
                 if is_scale(n) and n != SCALE and v is not None}  # fmt: skip
        return FleetSolution(trajectories, biases, unknowns[SCALE][1] if SCALE in unknowns else None, links)

    def pose_covariance(self, vehicle: str, t: float) -> FloatArray:
        """Marginal covariance of the vehicle's keyframe at or before ``t`` (on request: it costs).

        Args:
            vehicle: The vehicle.
            t: Time (s).

        Returns:
            3x3, in GTSAM's ``Pose2`` tangent: body-frame position (m), heading (rad).
        """
        chain = self._chain(vehicle)
        return self._core.solver.joint_covariance([chain.keys[chain.index(t)]])

    def odometry_scales(self) -> dict[str, tuple[float, float]]:
        """Each vehicle's odometry scale error and its one-sigma, where it is an unknown (``scale_unknown``).

        Returns:
            Vehicle -> ``(s, sigma)``: its DR distance reads ``(1 + s)`` times the true one. Empty
            when the scales are held (``scale_unknown="off"``, or a batch not yet finalised).
        """
        if self._batch_scales:
            return dict(self._batch_scales)
        # From the solution, not the solver's current values: after finalize an incremental
        # solver's polished minimum is the solution, its own estimate lags it.
        values, cov = self.solution(), self._core.solver.joint_covariance
        return {v: (values.atDouble(k), float(np.sqrt(cov([k])[0, 0]))) for v, k in self._core.scale_keys.items()}

    def unknown_sigmas(self) -> dict[str, float]:
        """One-sigma of each range unknown: link biases (m), ``"range_scale"`` and ``"range_scale.<link>"``."""
        unknowns = self._core.static_values()
        cov = self._core.solver.joint_covariance
        return {n: float(np.sqrt(cov([k])[0, 0])) for n, (k, _) in unknowns.items()}

    @indeterminate_is_estimator_error
    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction of ``config.pair`` at ``t``: the LV's track error minus the FV's.

        As :func:`~coopnav.estimators.graph.relative.relative_estimate` gives it.

        Args:
            t: Time (default: the FV's newest keyframe).

        Returns:
            The estimate.

        Raises:
            EstimatorError: If either vehicle of the pair has no keyframes yet.
        """
        return self.correction(self.config.pair, t)

    @indeterminate_is_estimator_error
    def correction(self, pair: Pair, t: float | None = None) -> RelativeEstimate:
        """The correction of any two vehicles at ``t`` (``pair.lv``'s track error minus ``pair.fv``'s).

        One joint marginal of the two vehicles' keyframes at or before ``t``: ask it only
        where it is wanted (a pair's range times).

        Args:
            pair: The two vehicles (both with keyframes).
            t: Time (default: the FV's newest keyframe).

        Returns:
            The estimate (its covariance: the correction's, so the LV's relative position's).

        Raises:
            EstimatorError: If either vehicle has no keyframes yet.
        """
        self._chain(pair.lv)
        when = self._chain(pair.fv).times[-1] if t is None else t
        ends = ((pair.lv, self.tracks[pair.lv]), (pair.fv, self.tracks[pair.fv]))
        return relative_estimate(self._core, self.solution(), ends, when)

"""The one pose-graph core: a chain of keyframes per vehicle, beacons, ranges and range unknowns.

Each vehicle has ``Pose2`` nodes (``x = north, y = east, theta = heading``),
keyed with GTSAM's multi-robot ``LabeledSymbol`` (``x``, the vehicle's label,
the node's index): a node at its DR origin, with a loose prior (position, and
heading, which carries a constant compass bias: it only turns the whole DR
track about its origin), and one at the time of every range it takes part in
(ranges at one time share it), and nowhere else, so the graph grows with the
ranges, not with the DR rate. Consecutive nodes are tied by
``BetweenFactorPose2`` from the DR increment in the body frame, with noise
that grows with the distance (and, for heading, with time); a slowly varying
compass bias becomes a small heading random walk. Beacons are ``Point2``
variables pinned by a tight prior; link biases and range scales (one common, or
a link's own) are ``double`` variables with zero-mean priors.

The views decide which messages make which factors:
:class:`~coopnav.estimators.graph.pair.PairGraph` (two vehicles, a correction
out) and :class:`~coopnav.estimators.graph.fleet.FleetGraph` (any number of
vehicles and beacons, tracks out). Both use this core and its solvers
(:mod:`coopnav.estimators.graph.solvers`), so each mode is the same algorithm
in both.

Gauge: ranges see neither a common translation nor a common rotation of the
vehicles; the origin priors (or beacons) hold them.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import gtsam
import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.graph import keys as key_chars
from coopnav.estimators.graph.config import GraphConfig
from coopnav.estimators.graph.factors import link_name, pose_of
from coopnav.estimators.graph.folds import folded_matching
from coopnav.estimators.graph.keys import LABELS, SCALE, Chain, is_scale, odometry_scale_key, scale_name
from coopnav.estimators.graph.polish import Proxy, polish
from coopnav.estimators.graph.profile import UnknownRange, minimum
from coopnav.estimators.graph.relinearize import Thresholds, thresholds
from coopnav.estimators.graph.rigid import moved_rigidly
from coopnav.estimators.graph.scaled_odometry import held_scales, scaled_odometry_factor
from coopnav.estimators.graph.solvers import BatchSolver, Solver, make_solver
from coopnav.estimators.graph.terms import OdometryTerm, RangeTerm, Term, remade, unknowns
from coopnav.estimators.parts import RobustKernel
from coopnav.estimators.track import DrTrack

_LOG = logging.getLogger(__name__)


class PoseGraph:
    """The core (see the module docstring).

    Attributes:
        config: Its settings.
        chains: Each vehicle's keyframes, in order of their first range.
        ranges_used: Range factors added.
        gauge: The vehicle whose DR origin fixes the frame when no beacon does (the pair's FV,
            or the fleet's first vehicle without it): its origin has ``prior.origin_sigma_m``,
            every other ``prior.offset_origin_sigmas()``. With beacons every origin has
            ``prior.origin_sigma_m``: the beacons' survey frame is the one the vehicles'
            surface fixes (their DR origins) are in.
        reseeded: Times the solver was restarted on another branch.
        terms: Batch: what each factor was made from, in the solver's order (:meth:`renoise`).
    """

    def __init__(self, config: GraphConfig, solver: Solver | None = None) -> None:
        """Create an empty graph.

        Args:
            config: Settings.
            solver: The solver (default: the mode's; a benchmark passes an instrumented one).
        """
        self.config = config
        self.solver: Solver = solver if solver is not None else make_solver(config.solver)
        self.chains: dict[str, Chain] = {}
        self.ranges_used = 0
        self._static: dict[str, int] = {}  # beacons, link biases, the scale: name -> key
        self._scales: dict[str, int] = {}  # incremental: each vehicle's odometry scale error -> key
        self._scaled: dict[tuple[int, int], OdometryTerm] = {}  # their odometry factors' terms, by nodes
        self._record = gtsam.NonlinearFactorGraph()  # incremental modes: every factor, if kept
        self._custom: list[UnknownRange] = []  # and, then, the custom ranges among them (the polish's proxy)
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps: dict[int, float] = {}
        self._new_unknowns: list[UnknownRange] = []
        self._gathered = 0
        self._range_sigma_min = math.inf  # the smallest range sigma so far: the relinearisation thresholds'
        self._relinearize: Thresholds | None = None
        self.reseeded = 0
        self.gauge = config.pair.fv
        self.terms: list[Term] = []
        self.origin_priors: dict[str, Any] = {}  # each vehicle's origin prior (what a rigid move of its chain changes)

    # --- construction -----------------------------------------------------------------------
    def _insert(self, key: int, value: Any, t: float) -> None:
        self._new_values.insert(key, value)
        self._new_stamps[key] = t

    def _add_factor(self, factor: Any, term: Term | None = None) -> None:
        self._new_graph.add(factor)
        if self.config.solver.mode == "batch":
            self.terms.append(factor if term is None else term)
            unknown = term.unknown(self.config, self._new_graph.size() - 1) if isinstance(term, RangeTerm) else None
            if unknown is not None:
                self._new_unknowns.append(unknown)
        if self.config.solver.mode != "batch" and self.config.solver.keep_history:
            self._record.add(factor)
            custom = term.unknown(self.config, self._record.size() - 1) if isinstance(term, RangeTerm) else None
            if custom is not None:
                self._custom.append(custom)

    def _current(self, key: int) -> Any:
        """A pose's newest value: not yet handed to the solver, or the solver's."""
        if self._new_values.exists(key):
            return self._new_values.atPose2(key)
        return self.solver.current(key)

    def _current_scale(self, vehicle: str) -> float:
        """A vehicle's odometry scale error now: its unknown's newest value, else the configured one."""
        key = self._scales.get(vehicle)
        if key is None:
            return self.config.scale_of(vehicle)
        if self._new_values.exists(key):
            return float(self._new_values.atDouble(key))
        return self.solver.current_scalar(key)

    def scales(self) -> dict[str, float]:
        """Each vehicle's odometry scale error as the graph holds it now (estimated or configured)."""
        return {vehicle: self._current_scale(vehicle) for vehicle in self.chains}

    @property
    def scale_keys(self) -> dict[str, int]:
        """Each vehicle's odometry scale unknown's key (none unless ``config.scale_in_state``)."""
        return dict(self._scales)

    def refusal(self, vehicle: str, track: DrTrack, t: float) -> str | None:
        """Why a range at ``t`` cannot join the vehicle's chain (``None`` if it can).

        ``"before DR origin"``: older than the vehicle's first DR sample.
        ``"older than a node"``: a later range already made a node (keyframes are made in
        time order: the DR between them is already an odometry factor).
        """
        if t < track.origin.t:
            return "before DR origin"
        chain = self.chains.get(vehicle)
        if chain is not None and t < chain.times[-1]:
            return "older than a node"
        return None

    def node(self, vehicle: str, track: DrTrack, t: float, extra_m: float = 0.0) -> int:
        """The key of the vehicle's keyframe at ``t``, made with its odometry factor if new.

        Args:
            vehicle: The vehicle.
            track: Its DR track.
            t: The time (not older than its newest node: see :meth:`refusal`).
            extra_m: Extra odometry position sigma (a track from status reports).

        Returns:
            The key.
        """
        chain = self.chains.get(vehicle)
        if chain is None:
            chain = self._new_chain(vehicle, track)
        if t == chain.times[-1]:
            return chain.keys[-1]
        prev_dr, prev_key = chain.dr[-1], chain.keys[-1]
        dr = track.at(t)
        dr_between = pose_of(prev_dr).between(pose_of(dr))
        scale = 1.0 + self._current_scale(vehicle)  # the DR distance reads (1 + s) times the true one
        between = gtsam.Pose2(dr_between.x() / scale, dr_between.y() / scale, dr_between.theta())
        key = chain.append(dr)
        # Start from the current estimate of the node before (not raw DR), so the
        # linearisation point follows the solution as the drift grows.
        self._insert(key, self._current(prev_key).compose(between), t)
        term = OdometryTerm(vehicle, (prev_key, key), (dr_between.x(), dr_between.y(), dr_between.theta()),
                            track.distance_between(prev_dr.t, t), t - prev_dr.t, extra_m)  # fmt: skip
        if vehicle in self._scales:
            self._scaled[term.keys] = term
            self._add_factor(scaled_odometry_factor(term.noise(self.config), term.keys, self._scales[vehicle],
                                                    term.increment))  # fmt: skip
        else:
            self._add_factor(term.factor(self.config), term)
        return key

    def _new_chain(self, vehicle: str, track: DrTrack) -> Chain:
        if len(self.chains) == len(LABELS):
            raise EstimatorError(f"{vehicle!r}: the graph holds at most {len(LABELS)} vehicles")
        chain = self.chains[vehicle] = Chain(LABELS[len(self.chains)])
        origin = track.origin
        key = chain.append(origin)
        self._insert(key, pose_of(origin), origin.t)
        prior = self.config.prior
        # The gauge is pinned; every other origin is unknown by the initial offset. With beacons
        # the frame is their survey's, where each DR origin is a surface fix: all are pinned alike.
        pinned = vehicle == self.gauge or bool(self.config.beacons)
        sigmas = prior.origin_sigmas() if pinned else prior.offset_origin_sigmas()
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.array(sigmas))
        self.origin_priors[vehicle] = gtsam.PriorFactorPose2(key, pose_of(origin), noise)
        self._add_factor(self.origin_priors[vehicle])
        if self.config.scale_in_state:
            scale_key = self._scales[vehicle] = odometry_scale_key(chain.label)
            start = self.config.scale_of(vehicle)
            self._insert(scale_key, start, origin.t)
            scale_noise = gtsam.noiseModel.Isotropic.Sigma(1, prior.scale_error_sigma)
            self._add_factor(gtsam.PriorFactorDouble(scale_key, start, scale_noise))
        return chain

    def static(self, name: str, t: float) -> int:
        """The key of a beacon, a link's bias or the scale (made, with its prior, if new)."""
        if name in self._static:
            return self._static[name]
        cfg = self.config
        # Beacons (Point2) and range unknowns (double) get their own characters: iSAM2's thresholds are per character.
        char = key_chars.BEACON_CHR if name in cfg.beacons else key_chars.RANGE_UNKNOWN_CHR
        key = int(gtsam.symbol(char, len(self._static)))
        self._static[name] = key
        if name in cfg.beacons:
            where = np.array(cfg.beacons[name][:2], dtype=np.float64)  # a Point2
            self._insert(key, where, t)
            noise = gtsam.noiseModel.Isotropic.Sigma(2, cfg.beacon_sigma(name))
            self._add_factor(gtsam.PriorFactorPoint2(key, where, noise))
        else:
            sigma = cfg.ranges.scale_sigma if is_scale(name) else cfg.ranges.bias_sigma_m
            self._insert(key, 0.0, t)
            self._add_factor(gtsam.PriorFactorDouble(key, 0.0, gtsam.noiseModel.Isotropic.Sigma(1, sigma)))
        return key

    def add_range(
        self, ends: tuple[str, str], keys: tuple[int, int], t: float, horizontal_m: float, sigma_m: float
    ) -> Any:
        """A range factor between a vehicle's node and another vehicle's node or a beacon.

        Args:
            ends: The two ends' names (the first a vehicle).
            keys: Their keys (from :meth:`node`, or :meth:`static` for a beacon).
            t: The range's time.
            horizontal_m: The range projected to the horizontal.
            sigma_m: The range's own one-sigma (the link's ``range_sigma_by_link``, then
                ``ranges.sigma_m``, win).

        Returns:
            The range factor.
        """
        cfg = self.config
        link = link_name(*ends)
        bias = self.static(link, t) if cfg.ranges.biased(link) else None
        which = cfg.ranges.scale_of(link)
        scale = None if which is None else self.static(SCALE if which == "common" else scale_name(link), t)
        term = RangeTerm(ends, keys, ends[1] not in cfg.beacons, horizontal_m, sigma_m, bias, scale)
        self._range_sigma_min = min(self._range_sigma_min, cfg.range_sigma(ends, sigma_m))
        factor = term.factor(cfg)
        self._add_factor(factor, term)
        self.ranges_used += 1
        self._gathered += 1
        return factor

    # --- solving ----------------------------------------------------------------------------
    def flush(self, *, force: bool = False) -> None:
        """Hand what was gathered to the solver (incremental: once ``update_every`` ranges are in).

        Args:
            force: Hand it over whatever was gathered (the start batch too).
        """
        solver_cfg = self.config.solver
        if self._new_graph.size() == 0:
            return
        if not force and solver_cfg.mode != "batch":
            first = self.ranges_used == self._gathered
            wanted = solver_cfg.start_ranges if first and solver_cfg.start_ranges else solver_cfg.update_every
            if self._gathered < wanted:
                return
        keep = [*self._static.values(), *self._scales.values(),
                *(k for c in self.chains.values() for k in (c.keys[0], c.keys[-1]))]  # fmt: skip
        self.solver.add(self._new_graph, self._new_values, self._gathered, stamps=self._new_stamps, keep=keep,
                        unknowns=self._new_unknowns, relinearize=self.relinearize_thresholds())  # fmt: skip
        self._new_graph = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        self._new_stamps = {}
        self._new_unknowns = []
        self._gathered = 0

    def relinearize_thresholds(self) -> Thresholds | None:
        """The incremental solvers' relinearisation thresholds (:mod:`.relinearize`), fixed at the first ranges.

        They derive from the smallest range sigma of the ranges handed over first; before any
        range, ``None`` (the solver's single threshold).
        """
        if self._relinearize is None and math.isfinite(self._range_sigma_min):
            self._relinearize = thresholds(self.config, self._range_sigma_min)
        return self._relinearize

    def solution(self) -> gtsam.Values:
        """The current estimate of every variable in the solver (everything gathered handed over first)."""
        self.flush(force=True)
        return self.solver.solution()

    def finalize(self) -> None:
        """Bring the solution to its graph's minimum (the end of a log)."""
        self.flush(force=True)
        if isinstance(self.solver, BatchSolver) and self.config.robust.kind == "tukey" and not self.solver.settled:
            # Tukey's weight is zero beyond its width, so ranges on nodes still at dead reckoning
            # from the last checkpoint would pull them nowhere (the kernels bench: 511 m off).
            # Start from the Cauchy minimum instead, whose influence never vanishes.
            cauchy = replace(self.config, robust=RobustKernel())
            self.solver.reseed(minimum(remade(self.terms, cauchy), unknowns(self.terms, cauchy), self.solver.guess()))
        self.solver.finalize(self._polish_proxy())

    def _polish_proxy(self) -> Proxy | None:
        """The incremental polish's proxy, if it has Python factors to hold."""
        return self._proxy if self._scales or self._custom else None

    def _proxy(self, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> gtsam.NonlinearFactorGraph:
        """Polish's proxy: ``graph`` with the scaled odometry and the custom ranges built-in at ``values``' unknowns."""
        held = held_scales(graph, values, self.config, self._scales, self._scaled) if self._scales else graph
        return folded_matching(held, values, self._custom)

    def minimum(self) -> gtsam.Values:
        """The incremental solver's own factors' minimum from its current solution (:func:`polish`, unchanged)."""
        return polish(self.solver.factors(), self.solver.solution(), self._polish_proxy())

    def factors(self) -> gtsam.NonlinearFactorGraph:
        """Every factor added (the fixed-lag solver itself keeps only its window).

        Raises:
            EstimatorError: If the incremental graph keeps no record (``keep_history=False``).
        """
        self.flush(force=True)
        if self.config.solver.mode == "batch":
            return self.solver.factors()
        if not self.config.solver.keep_history:
            raise EstimatorError("factors(): this graph keeps no record of its factors (keep_history=False)")
        return self._record

    def pose(self, values: gtsam.Values, key: int) -> Any:
        """A node's pose in a solution, or its last estimate if the window marginalised it."""
        if values.exists(key):
            return values.atPose2(key)
        last = self.solver.marginalised(key)
        if last is not None:
            return last
        raise EstimatorError(f"node {gtsam.DefaultKeyFormatter(key)} has no estimate; ask after a range")

    @property
    def static_names(self) -> tuple[str, ...]:
        """The beacons, link biases and scales in the graph (each made by its first range)."""
        return tuple(self._static)

    def static_values(self) -> dict[str, tuple[int, float | None]]:
        """Each range unknown's key and value (``None`` if it left the window)."""
        values = self.solution()
        return {n: (k, values.atDouble(k) if values.exists(k) else None)
                for n, k in self._static.items() if n not in self.config.beacons}  # fmt: skip

    # --- other branches ------------------------------------------------------------------------
    @property
    def held(self) -> gtsam.Values:
        """The starting values not yet handed to the solver (the delayed start edits them)."""
        return self._new_values

    def current_values(self) -> gtsam.Values:
        """Every variable's current value without a new solve: the batch's last checkpoint guess.

        With a fixed-lag window the marginalised nodes' last estimates are added, so the
        values cover the whole record.
        """
        self.flush(force=True)
        values = gtsam.Values(self.solver.guess())
        for key, pose in self.solver.retired_poses().items():
            if not values.exists(key):
                values.insert(key, pose)
        return values

    def comparable(self) -> gtsam.NonlinearFactorGraph:
        """The factors two branches' values are compared on (their ``error`` is half the robust chi-square).

        Batch and iSAM2: every factor ever added. Fixed-lag: the window's own factors, not
        the marginals of what left it (those are linear at the old branch, so they
        would hold any other branch off). Without a record, the solver's own factors.
        """
        mode = self.config.solver.mode
        if mode == "fixed-lag":
            window = gtsam.NonlinearFactorGraph()
            factors = self.solver.factors()
            for i in range(factors.size()):
                f = factors.at(i)
                if f is not None and not isinstance(f, gtsam.LinearContainerFactor):
                    window.add(f)
            return window
        if mode == "batch" or not self.config.solver.keep_history:
            return self.solver.factors()
        return self._record

    def turned(self, values: gtsam.Values, vehicle: str, move: Any) -> gtsam.Values:
        """A copy of ``values`` with every pose of the vehicle's chain moved rigidly by ``move`` (a Pose2)."""
        return moved_rigidly(values, self.chains[vehicle].keys, move)

    @property
    def can_reseed(self) -> bool:
        """Whether :meth:`reseed` can restart the solver (iSAM2 needs the record).

        Not the fixed-lag smoother: rebuilt from the record its window went wrong (the sample
        log's final error 313 m), so a better branch there is flagged, not taken.
        """
        mode = self.config.solver.mode
        return mode == "batch" or (mode == "isam2" and self.config.solver.keep_history)

    def reseed(self, values: gtsam.Values) -> None:
        """Restart the solver from other values of every variable (another branch).

        The batch takes them as its guess; iSAM2 is rebuilt from the record of every factor.

        Raises:
            EstimatorError: For a graph that cannot restart (:attr:`can_reseed`).
        """
        self.flush(force=True)
        if not self.can_reseed:
            raise EstimatorError("reseed: only batch and iSAM2 with keep_history=True can restart on another branch")
        if isinstance(self.solver, BatchSolver):
            self.solver.reseed(values)
        else:
            self.solver = make_solver(self.config.solver)
            self.solver.add(self._record, values, self.ranges_used, relinearize=self.relinearize_thresholds())
        self.reseeded += 1

    def renoise(self, config: GraphConfig) -> None:
        """Batch: make every odometry and range factor again under ``config`` (its noise and scales).

        The factors are remade from :attr:`terms` (priors kept as they are); the next
        solution starts from the current one (a warm start: no checkpoint solves, no
        branch search).

        Raises:
            EstimatorError: For an incremental solver (it keeps no terms).
        """
        self.flush(force=True)
        if not isinstance(self.solver, BatchSolver):
            raise EstimatorError(
                f"renoise: only the batch graph can be re-noised, not mode={self.config.solver.mode!r}"
            )
        values = self.solver.guess()
        self.config = config
        self.solver.rebuild(remade(self.terms, config), unknowns(self.terms, config))
        self.solver.reseed(values)

    def forget(self, tracks: Mapping[str, DrTrack]) -> None:
        """Bounded history: drop what no later factor or query can use.

        DR samples older than each vehicle's newest node (the factors hold them);
        in fixed-lag mode, DR samples before the window and nodes from before two
        windows (those between one and two windows back stay, so asking for those
        times still says "older than the window" rather than answering from the origin).
        """
        lag = self.config.solver.lag_s
        newest = max((c.times[-1] for c in self.chains.values()), default=None)
        if newest is None:
            return
        for vehicle, chain in self.chains.items():
            cutoff = chain.times[-1]
            if self.config.solver.mode == "fixed-lag":
                cutoff = min(cutoff, newest - lag)
                chain.forget_before(newest - 2.0 * lag)
            tracks[vehicle].forget_before(cutoff)

"""Offline smoothing of a whole fleet's log: every vehicle's DR and every range, in one factor graph.

Any number of vehicles, ranges between any pairs (:class:`~coopnav.estimators.graph.FleetGraph`
in batch mode: every range informs every time). Each vehicle's smoothed track is
given at each of its DR samples and, where the log has ground truth, scored
against it beside its raw DR (:mod:`coopnav.eval`: only inside the vehicle's
truth span; truth is not held past its ends).

The gauge: ranges between vehicles see only the fleet's shape, never a common
translation or rotation of all of it. Those are held by each vehicle's origin
prior (its DR start, which in the simulator is its true start). So every track
is scored twice: raw, in the frame the priors give, and after the one SE(2)
transform of the whole fleet that best fits the truth
(:func:`coopnav.eval.score_aligned`), which leaves only the shape error.
Range unknowns (link biases and scales) are reported with their sigmas
(:attr:`FleetResult.unknowns`), and so is each vehicle's odometry scale error
(:attr:`FleetResult.odometry_scales`).
With fixed beacons (:func:`fleet_config`'s) the frame is theirs: the ranges to
them fix the fleet's position (and, with two or more, its rotation) in the
frame they were surveyed in, so where the truth is in that frame too the raw
score is the absolute error.
"""

from __future__ import annotations

import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace

from coopnav.align import Se2
from coopnav.errors import ConfigError, CoopnavError
from coopnav.estimators.graph import FleetGraph, GraphConfig
from coopnav.estimators.graph.calibrate import Calibration
from coopnav.eval import ErrorStats, Truth, score_aligned, score_position
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.pipeline.fleet_pairs import PairTrack, pair_tracks
from coopnav.trajectory import Trajectory


def fleet_config(
    beacons: Mapping[str, tuple[float, ...]] | None = None, beacon_sigmas: Mapping[str, float] | None = None,
    base: GraphConfig | None = None,
    link_unknowns: tuple[Sequence[str], Sequence[str]] = ((), ()),
) -> GraphConfig:  # fmt: skip
    """The fleet graph's settings for smoothing a log: the log's beacons and link unknowns added to ``base``.

    Args:
        beacons: Fixed beacons: name -> ``(north, east)`` or ``(north, east, depth)`` (m).
        beacon_sigmas: Each beacon's survey one-sigma (m); one not named takes the graph's default.
        base: The other settings (default: batch, every part at its default).
        link_unknowns: The links (``"a~b"``, sorted) whose range bias, and those whose own range
            scale, are estimated (the topic map's ``link_bias`` and ``link_scale``), added to
            the ones ``base`` names.

    Returns:
        The settings; ``ranges.scale="auto"`` (the default) resolved: ``"common"`` with beacons, else ``"off"``.

    Raises:
        ConfigError: If ``base`` places a beacon the log places too.
    """
    cfg = base or GraphConfig()
    given = dict(beacons or {})
    both = sorted(set(cfg.beacons) & set(given))
    if both:
        raise ConfigError(f"beacon {both[0]!r} is placed by both the config and the log; give its position once")
    bias, scale = link_unknowns
    ranges = replace(cfg.ranges, bias_links=tuple(dict.fromkeys([*cfg.ranges.bias_links, *bias])),
                     scale_links=tuple(dict.fromkeys([*cfg.ranges.scale_links, *scale])))  # fmt: skip
    # Surveyed beacons are a length standard, so ranges to them see a sound-speed or time-base scale
    # error (Plaza's read 6.5 % long). Between vehicles alone, with each one's odometry scale an unknown
    # too, scaling the whole scene is left to the priors: there the default holds the range scale.
    ranges = ranges.resolved(observable=bool(cfg.beacons or given))
    return replace(cfg, beacons={**cfg.beacons, **given}, ranges=ranges,
                   beacon_sigma_by_name={**cfg.beacon_sigma_by_name, **(beacon_sigmas or {})})  # fmt: skip


@dataclass(frozen=True, slots=True)
class VehicleScore:
    """One vehicle's position errors against ground truth at its DR samples inside its truth's span (m).

    Attributes:
        vehicle: The vehicle.
        samples: DR samples scored.
        unscored: DR samples outside its truth's time span, left out.
        dr: Its raw DR's errors.
        raw: The smoothed track's, in the frame the origin priors give.
        aligned: The smoothed track's after the fleet's SE(2) alignment.
    """

    vehicle: str
    samples: int
    unscored: int
    dr: ErrorStats
    raw: ErrorStats
    aligned: ErrorStats

    def as_dict(self) -> dict[str, float | int | str]:
        """Flat result-file fields: the counts, then ``dr_``, ``raw_`` and ``aligned_`` statistics (``*_m``)."""
        out: dict[str, float | int | str] = {"vehicle": self.vehicle, "samples": self.samples,
                                             "unscored": self.unscored}  # fmt: skip
        for prefix, stats in (("dr_", self.dr), ("raw_", self.raw), ("aligned_", self.aligned)):
            out |= stats.as_dict(prefix)
        return out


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
        wall_s: Total time, tracks at every DR sample included (the pair tracks not).
        pairs: Link -> its pair-relative track (:mod:`coopnav.pipeline.fleet_pairs`), when asked.
        pairs_s: Time to make the pair tracks (0 when not asked).
        score_s: Of ``wall_s``, the time to read the truth and score the tracks against it.
        unknowns: Each range unknown the graph estimated -> ``(value, one-sigma)``: a link's
            bias by the link (``"a~b"``, m), ``"range_scale"`` and ``"range_scale.a~b"``
            (:mod:`~coopnav.estimators.graph.keys`).
        odometry_scales: Each vehicle's odometry scale error the graph estimated ->
            ``(value, one-sigma)`` (:meth:`~coopnav.estimators.graph.FleetGraph.odometry_scales`;
            empty with ``scale_unknown="off"``).
        calibration: The batch's calibration of its noise models on the log (``calibrate="auto"``),
            else ``None``.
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
    pairs: Mapping[str, PairTrack] = field(default_factory=dict)
    pairs_s: float = 0.0
    score_s: float = 0.0
    unknowns: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    odometry_scales: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    calibration: Calibration | None = None


def score_fleet(trajectories: Mapping[str, Trajectory], truth: Truth) -> tuple[dict[str, VehicleScore], Se2 | None]:
    """Score every vehicle's smoothed track and DR against the truth, raw and after one fleet alignment.

    Only samples inside a vehicle's truth span are scored (and the alignment fitted on them);
    the rest are counted in :attr:`VehicleScore.unscored`.

    Args:
        trajectories: Vehicle -> smoothed track, at times inside its DR track's span.
        truth: The log's truth and DR.

    Returns:
        ``(scores, alignment)``: the vehicles with truth and DR and at least one sample in
        their truth's span; empty and ``None`` when there is none.
    """
    tracks = {v: tr for v, tr in trajectories.items() if v in truth.dr}
    aligned, fit = score_aligned(tracks, truth)
    scores = {}
    for v, al in aligned.items():
        raw, dr = score_position(tracks[v], truth), score_position(truth.dr[v].at(tracks[v].t), truth)
        if raw is None or dr is None or raw.stats is None or dr.stats is None or al.stats is None:
            continue  # nothing of this vehicle inside its truth
        scores[v] = VehicleScore(v, raw.stats.n, raw.unscored, dr.stats, raw.stats, al.stats)
    return scores, fit


def smooth_fleet(
    records: Sequence[Message], config: GraphConfig | None = None, vehicles: Collection[str] | None = None,
    *, pairs: bool = False,
) -> FleetResult:  # fmt: skip
    """Smooth every vehicle of a log together (batch) and score them against its ground truth.

    Args:
        records: The log's records, in time order.
        config: The graph's settings (default :func:`fleet_config`; give ``mode="batch"``
            for a smoothed answer).
        vehicles: Smooth only these vehicles and the ranges among them (default: every
            vehicle with DR).
        pairs: Also give every ranged pair's relative track with its covariance
            (:func:`coopnav.pipeline.fleet_pairs.pair_tracks`: a joint marginal per range).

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
    graph.finalize()  # the minimum; a batch calibrates here, or frees the odometry scales
    solved = time.perf_counter()
    ranged = [v for v in graph.vehicles if graph.has_keyframes(v)]
    trajectories = {v: graph.trajectory(v, [p.t for p in graph.tracks[v].poses]) for v in ranged}
    tracked = time.perf_counter()
    truth = Truth.from_records(records)
    scores, fit = score_fleet(trajectories, truth)
    sigmas = graph.unknown_sigmas()
    unknowns = {n: (v, sigmas[n]) for n, (_, v) in graph.core.static_values().items() if v is not None}
    scales = graph.odometry_scales()
    done = time.perf_counter()
    relative = pair_tracks(graph, records, truth, trajectories) if pairs else {}
    return FleetResult(trajectories, scores, fit, ranges, graph.ranges_used, graph.keyframes, built - started,
                       solved - built, done - started, relative, time.perf_counter() - done,
                       done - tracked, unknowns, scales, graph.calibration)  # fmt: skip

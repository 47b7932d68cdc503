"""``coopnav smooth`` for a whole fleet: every vehicle's track from one factor graph of all the ranges.

The pair view (``--lv``/``--fv``) compares estimators of one follower's
relative error; a log of three robots, or of two without status reports to
say which leads, has no such pair. Then (or with ``--fleet``) the log is
smoothed as a fleet (:func:`coopnav.pipeline.fleet.smooth_fleet`) and each
vehicle's track is written as CSV and as a TUM trajectory (``evo_ape tum``
reads it beside a TUM export of the truth), with its score where the log has
truth. Every pair with ranges between them also gets its relative track,
``pairs/<a>~<b>.csv`` in the pair view's columns and covariance meaning
(:mod:`coopnav.cli.smooth_fleet_pairs`), scored in ``fleet.json``. Relative
times (``t_rel_s``) count from the log's start, as the pair view's do.

The gauge is stated in ``fleet.json``: ranges fix only the fleet's shape; its
common position and rotation come from each vehicle's origin prior, its DR
start. Scores are given raw (in that frame) and after the one SE(2) fit of
the whole fleet onto the truth, which leaves only the shape's error. A topic
map's fixed beacons (:mod:`coopnav.io.bags.beacons`) travel with the log and
enter the graph at their surveyed positions and sigmas: then the frame is the
beacons' own, absolute, and the raw score against truth in that frame is the
absolute error. A PyFG file's landmark priors are such beacons too.

``--config`` sets the graph (its odometry and range noise, range bias or
scale unknowns, robust kernel, prior and solver) as one ``[estimator.fg-batch]``
(or ``fg-isam2``, ``fg-fixed-lag``) table, read and refused as the pair view's
are; ``fleet.json`` records the estimator and the resolved config. The range
unknowns the graph estimated (link biases and scales) are in ``fleet.json``'s
``unknowns``, and each vehicle's odometry scale error in ``odometry_scales``
(``scale_unknown="auto"``, the default), each with its value and one-sigma. With fixed
beacons (a length standard) a batch calibrates its noise models and odometry scales on
the log (``--calibrate auto``, the graphs' default; :mod:`coopnav.estimators.graph.calibrate`),
in ``fleet.json``'s ``calibration`` with each value's standard error (``null``, with the
reason in ``calibration_note``, when it did not), and estimates a common range scale
(``ranges.scale="auto"``, :func:`~coopnav.pipeline.fleet.fleet_config`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from coopnav.cli.pair_check import vehicles_with_dr
from coopnav.cli.smooth_fleet_pairs import pairs_summary, write_pairs
from coopnav.cli.smooth_summary import log_start, time_origin
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph.config import Calibrate
from coopnav.frames import FloatArray
from coopnav.io.estimatorfile import fleet_config_from_file
from coopnav.io.formats.tum import tum_line
from coopnav.io.log import MissionLog
from coopnav.io.publish import OutputClaim
from coopnav.io.tables import format_csv_columns, format_table
from coopnav.messages import NavSample, RangeMeasurement
from coopnav.pipeline.fleet import FleetResult, fleet_config, smooth_fleet
from coopnav.trajectory import Trajectory

#: Vehicles in the pair view: a log with more has no one pair to compare estimators on.
_PAIR = 2
#: What the tracks' frame is, in words, for ``fleet.json``.
GAUGE = (
    "NED metres in the frame the vehicles' origin priors give (each vehicle's DR start): ranges fix only "
    "the fleet's shape, so 'raw' scores include the fleet's common offset and 'aligned' ones do not"
)
#: The frame with fixed beacons, in words.
BEACON_GAUGE = (
    "NED metres in the frame the topic map's fixed beacons were surveyed in (absolute): the ranges to them "
    "fix the fleet there and every vehicle's DR start is held in that frame too, so 'raw' scores are "
    "absolute errors where the truth is in that frame, and 'aligned' ones leave out any common offset"
)


def wants_fleet(args: argparse.Namespace, log: MissionLog) -> bool:
    """Whether to smooth the whole fleet: asked for, or no pair given and no pair to give.

    No pair: more than two vehicles have DR, or one does and fixed beacons place it
    (a robot and its beacons, as a PyFG file or the Plaza data hold).

    Args:
        args: Parsed arguments (``fleet``, ``lv``, ``fv``).
        log: The log.

    Returns:
        ``True`` for the fleet view.
    """
    if args.fleet:
        return True
    if args.lv is not None or args.fv is not None:
        return False
    n = len(vehicles_with_dr(log))
    return n > _PAIR or (n == 1 and bool(log.beacons))


def unplaced(log: MissionLog) -> dict[str, int]:
    """Range ends with neither DR nor a beacon's position, and the ranges to each: the graph cannot use them.

    Args:
        log: The log.

    Returns:
        Name -> ranges, sorted by name.
    """
    known = {*vehicles_with_dr(log)} | {b.name for b in log.beacons}
    counts: dict[str, int] = {}
    for r in log.records:
        if isinstance(r, RangeMeasurement):
            for end in {r.src, r.dst} - known:
                counts[end] = counts.get(end, 0) + 1
    return dict(sorted(counts.items()))


def _depth_at(dr: Sequence[NavSample], track: Trajectory) -> np.ndarray[Any, np.dtype[np.float64]]:
    """The vehicle's measured depth (its DR ``dr``) at the track's times (a pressure sensor's, the best there is)."""
    return np.interp(track.t, [r.t for r in dr], [r.depth for r in dr])


def _columns(track: Trajectory, t0: float) -> dict[str, FloatArray]:
    """``tracks/<vehicle>.csv``: the track at every DR sample, with its covariance if it has one."""
    columns = {"t": track.t, "t_rel_s": track.t - t0, "north": track.north, "east": track.east,
               "heading": track.heading}  # fmt: skip
    cov = track.covariance
    if cov is not None:
        columns |= {"var_north": cov[:, 0, 0], "cov_ne": cov[:, 0, 1], "var_east": cov[:, 1, 1]}
    return columns


def unranged(log: MissionLog, result: FleetResult) -> list[str]:
    """The vehicles with DR that no range reached, so the fleet graph has no track of them.

    Args:
        log: The log.
        result: The fleet's smoothing.

    Returns:
        Their names, sorted.
    """
    return sorted(set(vehicles_with_dr(log)) - set(result.trajectories))


def fleet_summary(log: MissionLog, result: FleetResult) -> dict[str, Any]:
    """What ``fleet.json`` holds: counts, timings, the gauge and each vehicle's score.

    Args:
        log: The log.
        result: The fleet's smoothing.

    Returns:
        The summary.
    """
    fit, beacons = result.alignment, log.beacons
    return {
        "log": str(log.path), "read_report": log.report.lines(), "gauge": BEACON_GAUGE if beacons else GAUGE,
        "beacons": {b.name: {"north_m": b.north, "east_m": b.east, "depth_m": b.depth, "sigma_m": b.sigma_m}
                    for b in beacons},
        "vehicles": sorted(result.trajectories), "unranged": unranged(log, result), "unplaced": unplaced(log),
        "ranges_in_log": result.ranges_in_log,
        "ranges_used": result.ranges_used, "keyframes": result.keyframes,
        "dr_samples": sum(len(tr.t) for tr in result.trajectories.values()), "build_s": result.build_s,
        "solve_s": result.solve_s, "wall_s": result.wall_s, "pairs_s": result.pairs_s,
        "time": time_origin(log_start(log)),
        "alignment": None if fit is None else {"north_m": fit.t_north, "east_m": fit.t_east, "rotation_rad": fit.theta},
        "scores": [result.scores[v].as_dict() for v in sorted(result.scores)],
        "pairs": pairs_summary(result.pairs),
        "unknowns": {n: {"value": v, "sigma": sd} for n, (v, sd) in sorted(result.unknowns.items())},
        "odometry_scales": {v: {"value": s, "sigma": sd} for v, (s, sd) in sorted(result.odometry_scales.items())},
        "calibration": None if result.calibration is None else result.calibration.as_dict(),
        "calibration_note": calibration_note(log, result),
    }  # fmt: skip


def calibration_note(log: MissionLog, result: FleetResult) -> str:
    """Why the fleet's noise models are (or are not) calibrated, in one line for ``fleet.json``."""
    if result.calibration is not None:
        return "calibrated on the log (fixed beacons give the length standard)"
    if not log.beacons:
        return (
            "not calibrated: no fixed beacon, so nothing is a length standard and each vehicle's "
            "odometry scale is left to its prior; the stated noise models are used"
        )
    return "not calibrated: calibrate='off' (or an incremental mode); the stated noise models are used"


def run_fleet(
    claim: OutputClaim,
    log: MissionLog,
    inputs: Mapping[str, Any],
    config_file: Path | None = None,
    calibrate: Calibrate | None = None,
) -> dict[str, Any]:
    """Smooth the fleet, write ``fleet.json``, per vehicle ``tracks/<vehicle>.csv`` and ``.tum``, per pair ``pairs/``.

    Times in the CSV files count from the log's start (``t_rel_s``; the pair view's origin).

    Args:
        claim: The claimed output directory.
        log: The log.
        inputs: The inputs' digests, recorded in ``fleet.json``.
        config_file: ``--config``: the graph's settings, one ``[estimator.NAME]`` table
            (:func:`~coopnav.io.estimatorfile.fleet_config_from_file`); default ``fg-batch``'s.
        calibrate: ``--calibrate``: over the config's own ``calibrate`` (``None``: keep it).

    Returns:
        The summary written to ``fleet.json`` (with the estimator and its resolved config).
    """
    name, base = fleet_config_from_file(config_file) if config_file else ("fg-batch", None)
    if calibrate is not None:
        base = dataclasses.replace(base or GraphConfig(), calibrate=calibrate)
    beacons = log.beacons
    unknowns = log.topic_map.link_unknowns() if log.topic_map is not None else ((), ())
    config = fleet_config({b.name: b.position for b in beacons}, {b.name: b.sigma_m for b in beacons}, base, unknowns)
    result = smooth_fleet(log.records, config, pairs=True)
    summary = fleet_summary(log, result) | {"inputs": dict(inputs), "estimator": name,
                                            "config": dataclasses.asdict(config)}  # fmt: skip
    t0 = log_start(log)
    dr: dict[str, list[NavSample]] = {}
    for r in log.of_type(NavSample):
        dr.setdefault(r.vehicle, []).append(r)
    with claim.staging() as stage:
        (stage / "tracks").mkdir()
        for vehicle, track in sorted(result.trajectories.items()):
            (stage / "tracks" / f"{vehicle}.csv").write_text(format_csv_columns(_columns(track, t0)))
            poses = zip(track.t, track.north, track.east, _depth_at(dr[vehicle], track), track.heading, strict=True)
            text = "".join(tum_line(*map(float, pose)) + "\n" for pose in poses)
            (stage / "tracks" / f"{vehicle}.tum").write_text(text)
        write_pairs(stage, result.pairs, t0)
        (stage / "fleet.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def fleet_warnings(summary: dict[str, Any]) -> list[str]:
    """One line per vehicle without a track and per range end the graph could not place."""
    lines = [f"{vehicle!r} has DR but no range to another vehicle: no track of it" for vehicle in summary["unranged"]]
    lines += [
        f"{count} ranges to {end!r}, which has no DR and no position: unused; "
        f"if it is a fixed beacon, give [beacons.{end}] north and east in the topic map"
        for end, count in summary["unplaced"].items()
    ]
    return lines


def fleet_table(summary: dict[str, Any]) -> str:
    """The per-vehicle score table the CLI prints (or a line saying there was no truth to score)."""
    if not summary["scores"]:
        return f"smoothed {len(summary['vehicles'])} vehicles; the log has no ground truth to score them\n"
    keep = ("vehicle", "samples", "dr_rmse_m", "raw_rmse_m", "aligned_rmse_m", "aligned_max_m")
    return format_table([{k: row[k] for k in keep if k in row} for row in summary["scores"]])

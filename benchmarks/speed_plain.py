"""``coopnav bench speed``, side by side: coopnav's smoothing of a bag against :mod:`benchmarks.plain_gtsam`.

Both run end to end on the same bag in the same process, one after the other:
reading, building, solving and the covariances each reports. coopnav's side is
what ``coopnav smooth --estimator fg-batch --calibrate off --bag none`` runs
(:func:`coopnav.io.log.read_log`, then :func:`coopnav.pipeline.replay.replay_log`,
which also gives both tracks at every FV DR sample and scores them), with the
output writing timed apart; ``--calibrate off`` because the plain graph is the
graph as stated (calibration is extra passes the hand-written script does not
make). The fleet view (``coopnav smooth --fleet``:
:func:`coopnav.pipeline.fleet.smooth_fleet`) is compared with the plain fleet
graph (no covariance: the fleet view reports none; every vehicle's track at each DR sample
on both sides, and coopnav's scoring against the truth timed apart, ``score_s``),
with the odometry scales held (:func:`held_fleet_config`): the plain graph does not
find them, as it does not calibrate.

:func:`plain_settings` fills the plain script's numbers from coopnav's config,
so the two build the same graph (``tests/benchmarks/test_speed_plain_gtsam.py``
checks it).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from benchmarks import plain_gtsam
from coopnav.cli.smooth_run import find_pair
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.graph.factors import MIN_SIGMA_M, MIN_SIGMA_RAD
from coopnav.io.bags import BagWriter
from coopnav.io.log import read_log
from coopnav.messages import Message
from coopnav.pipeline.fleet import fleet_config, smooth_fleet
from coopnav.pipeline.replay import LogResult, replay_log


def plain_settings(cfg: GraphConfig, gauge: str, pair: tuple[str, str] | None) -> plain_gtsam.Settings:
    """The plain script's numbers from a coopnav graph config (its defaults: the same graph).

    Args:
        cfg: coopnav's graph config (one odometry noise for all, no range unknowns, Cauchy).
        gauge: The vehicle whose origin is pinned (if the log has it, else the first range's source).
        pair: ``(lv, fv)`` for the pair view, ``None`` for the fleet.

    Returns:
        The settings.

    Raises:
        ValueError: If ``cfg`` has what the plain graph does not model.
    """
    unmodelled = (cfg.ranges.has_unknowns, cfg.odometry_by_vehicle, cfg.odometry_scale, cfg.range_sigma_by_link,
                  cfg.beacons, cfg.ranges.sigma_m is not None)  # fmt: skip
    if cfg.robust.kind != "cauchy" or any(unmodelled):
        raise ValueError("the plain graph models a Cauchy kernel, one DR noise and each range's own sigma only")
    prior, odo = cfg.prior, cfg.odometry
    return plain_gtsam.Settings(
        gauge=gauge, origin_sigma_m=prior.origin_sigma_m, offset_sigma_m=prior.offset_sigma_m,
        heading_sigma_rad=math.radians(prior.compass_bias_sigma_deg), along_frac=odo.along_sigma_frac,
        cross_frac=odo.cross_sigma_frac, walk_rad_per_sqrt_h=math.radians(odo.heading_walk_deg_per_sqrt_h),
        min_sigma_m=MIN_SIGMA_M, min_sigma_rad=MIN_SIGMA_RAD, cauchy_k=cfg.robust.k, pair=pair,
    )  # fmt: skip


def held_fleet_config() -> GraphConfig:
    """The fleet view's config with its odometry scales held (``scale_unknown="off"``): the plain fleet graph's."""
    return dataclasses.replace(fleet_config(), scale_unknown="off")


def write_bag(records: Iterable[Message], path: Path) -> int:
    """Write records to a ROS1 bag (the logs both sides read); how many."""
    with BagWriter(path, {"generator": "benchmarks.speed_plain"}) as bag:
        for record in records:
            bag.write(record)
        return bag.count


def coopnav_pair(bag: Path, pair: tuple[str, str]) -> tuple[LogResult, dict[str, float]]:
    """``coopnav smooth --estimator fg-batch --calibrate off --lv LV --fv FV`` without its outputs, timed.

    Args:
        bag: The log.
        pair: ``(lv, fv)``.

    Returns:
        The result and ``read_s``, ``smooth_s`` (build, solve, covariance at every range,
        the tracks and their scores) and ``wall_s``.
    """
    started = time.perf_counter()
    log = read_log(bag)
    read = time.perf_counter()
    result = replay_log(log.records, "fg-batch", find_pair(log, *pair), calibrate="off")
    done = time.perf_counter()
    return result, {"read_s": read - started, "smooth_s": done - read, "wall_s": done - started,
                    "messages": float(len(log.records))}  # fmt: skip


def coopnav_fleet(bag: Path) -> dict[str, float]:
    """``coopnav smooth --fleet`` without its outputs, timed (``read_s``, ``smooth_s``, ``wall_s``).

    ``score_s`` is the part of ``smooth_s`` that reads the truth and scores the tracks: the
    plain script has no truth to score, so the side-by-side ratio leaves it out.
    """
    started = time.perf_counter()
    log = read_log(bag)
    read = time.perf_counter()
    result = smooth_fleet(log.records, held_fleet_config())
    done = time.perf_counter()
    return {"read_s": read - started, "smooth_s": done - read, "wall_s": done - started,
            "messages": float(len(log.records)), "keyframes": float(result.keyframes),
            "score_s": result.score_s}  # fmt: skip


def side_by_side(bag: Path, *, fleet: bool, pair: tuple[str, str] = ("lv", "fv")) -> dict[str, Any]:
    """Both sides on one bag, coopnav first, then the plain script; the ratio of their wall times.

    Args:
        bag: The log.
        fleet: Compare the fleet views (else the pair view of ``pair``).
        pair: ``(lv, fv)`` of the pair view (the FV is the gauge).

    Returns:
        Each side's seconds, the message count, the factor counts and ``ratio`` (coopnav / plain).
    """
    if fleet:
        ours = coopnav_fleet(bag)
        cfg = held_fleet_config()  # its gauge, as the fleet graph's: its FV if the log has it, else the first source
        plain = plain_gtsam.smooth(bag, plain_settings(cfg, cfg.pair.fv, None))
    else:
        _, ours = coopnav_pair(bag, pair)
        plain = plain_gtsam.smooth(bag, plain_settings(GraphConfig(calibrate="off"), pair[1], pair))
    return {"coopnav": ours, "plain": plain.seconds, "factors": plain.graph.factors.size(),
            "messages": ours["messages"], "ratio": same_job_s(ours) / plain.seconds["wall_s"]}  # fmt: skip


def same_job_s(ours: dict[str, float]) -> float:
    """The coopnav wall time of the plain script's job: without the scoring against the truth (fleet)."""
    return ours["wall_s"] - ours.get("score_s", 0.0)

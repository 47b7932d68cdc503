"""What ``smooth.json`` says beyond the scores: the inputs, the time origin, the gauge and what was scored.

Enough to tell later what a result was made from and how to read it: the SHA-256
of every input file (the log, or every file of a ROS2 bag directory; the topic
map and estimator config, if given), the stamp ``t = 0`` of the relative times
is (the log's first record), the frame the tracks are in (the FV's DR frame, the
gauge: ranges cannot see a common shift or turn of both vehicles), and per
estimator which estimates and track samples the truth scored and why the others
were not.
"""

from __future__ import annotations

import datetime
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from coopnav.errors import ConfigError, LogFormatError
from coopnav.eval import Score
from coopnav.io.bags.truthfiles import TruthFile
from coopnav.io.digest import input_sha256
from coopnav.io.log import MissionLog
from coopnav.io.screen import record_time
from coopnav.messages import GroundTruth, NavSample
from coopnav.pipeline.replay import LogResult

#: Why a sample is left unscored: :class:`coopnav.eval.Score` scores only where the truth covers its time.
_UNSCORED_WHY = "the truth does not cover its time"


def log_start(log: MissionLog) -> float:
    """The log's start: its earliest record's stamp (s; a status message's receipt); relative times count from it.

    Args:
        log: The log (records in time order; at least one).

    Returns:
        The stamp.
    """
    return min(map(record_time, log.records))


def time_origin(t0: float) -> dict[str, object]:
    """How ``t_rel_s`` and the plot's time axis relate to the log's stamps.

    Args:
        t0: The log's start (s).

    Returns:
        The stamp of ``t = 0`` and that stamp read as Unix time (UTC; a simulated log's
        stamps start at 0, so it reads as 1970; ``None`` past what a date can hold).
    """
    try:
        utc: str | None = datetime.datetime.fromtimestamp(t0, datetime.UTC).isoformat()
    except (OverflowError, ValueError, OSError):  # a stamp past year 9999 is no date, though a valid time
        utc = None
    return {"t0_stamp_s": t0, "t0_utc": utc, "relative": "t_rel_s = t - t0_stamp_s"}


def input_digests(
    log_path: Path,
    ros2_dir: Path | None,
    config: Path | None,
    topics: Path | None,
    truth_files: Sequence[TruthFile] = (),
) -> dict[str, Any]:
    """The SHA-256 of every input (see the module docstring).

    Args:
        log_path: The log as given.
        ros2_dir: The ROS2 bag directory the log is (``None`` for a ROS1 bag or a JSONL log).
        config: The estimator config, if given.
        topics: The topic map, if given.
        truth_files: The TUM truth files that map names (as loaded, so it is read once).

    Returns:
        ``{"log": {"path", "sha256": {file: digest}}, "config": ..., "topics": ...}`` (the last
        two ``None`` when not given), and ``"truth_files"``: each TUM truth file the topic map
        names, vehicle -> ``{"path", "sha256"}`` (empty without any).

    Raises:
        CoopnavError: If an input cannot be read (the input door's one line).
    """
    hashed = ros2_dir if ros2_dir is not None else log_path
    out: dict[str, Any] = {"log": {"path": str(hashed), "sha256": input_sha256(hashed, "", LogFormatError)}}
    for key, path, what in (("config", config, "estimator config"), ("topics", topics, "topic map")):
        out[key] = None if path is None else {"path": str(path), "sha256": input_sha256(path, what, ConfigError)}
    out["truth_files"] = {f.vehicle: {"path": str(f.path), "sha256": input_sha256(f.path, "TUM truth", LogFormatError)}
                          for f in truth_files}  # fmt: skip
    return out


def gauge(result: LogResult, log: MissionLog) -> dict[str, object]:
    """The frame the tracks and corrections are in: the FV's DR frame.

    Args:
        result: Any estimator's result (they share the pair).
        log: The log.

    Returns:
        The vehicle whose DR is the frame and where its DR starts.
    """
    fv = result.pair.fv
    first = next(r for r in log.records if isinstance(r, NavSample) and r.vehicle == fv)
    return {"frame": f"the DR frame of {fv!r}", "vehicle": fv,
            "origin": {"t": first.t, "north_m": first.north, "east_m": first.east},
            "why": "ranges see only the relative position; the LV's track is LV DR + correction in it"}  # fmt: skip


def _scored(got: Score | None, what: str) -> dict[str, object]:
    if got is None:
        return {"scored": 0, "unscored": "all", "why": f"no truth of both vehicles for the {what}"}
    out: dict[str, object] = {"scored": int(got.scored.sum()), "unscored": got.unscored}
    return out | ({"why": _UNSCORED_WHY} if got.unscored else {})


def score_use(log: MissionLog, results: Sequence[LogResult]) -> dict[str, object]:
    """What the scores used: the truth's source and, per estimator, what was scored.

    Args:
        log: The log.
        results: One result per estimator.

    Returns:
        The truth source, the vehicles with truth and, per estimator, the estimates
        (correction) and track samples scored and left unscored.
    """
    truthed = sorted({r.vehicle for r in log.records if isinstance(r, GroundTruth)})
    per: Mapping[str, object] = {
        r.estimator: {"correction": _scored(r.correction, "correction"), "track": _scored(r.relative, "track"),
                      # Scored like the others (their error is dead reckoning's), though no correction.
                      "prior_estimates": sum(e.status == "prior" for e in r.estimates)}
        for r in results
    }  # fmt: skip
    return {"truth": "the log's ground-truth records" if truthed else None, "vehicles_with_truth": truthed,
            "correction_truth": "(LV true - LV DR) - (FV true - FV DR) at each estimate's time",
            "track_truth": "LV true - FV true at each FV DR sample", "estimators": per}  # fmt: skip


def coverage(log: MissionLog, results: Sequence[LogResult]) -> dict[str, float]:
    """Where the tracks end and from when they are DR-propagated (the last range), as stamps (s).

    Args:
        log: The log that was smoothed.
        results: One result per estimator (the first one's FV track is every result's).

    Returns:
        ``log_end_stamp_s``, ``tracks_end_stamp_s`` and ``last_range_stamp_s``.
    """
    fv = results[0].fv_track
    last_range = max(r.estimates[-1].t for r in results)
    return {"log_end_stamp_s": max(map(record_time, log.records)), "tracks_end_stamp_s": float(fv.t[-1]),
            "last_range_stamp_s": last_range}  # fmt: skip

"""What ``coopnav smooth`` does (:mod:`coopnav.cli.smooth` defines its arguments)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from coopnav.cli.pair_check import check_pair_ranges, links_text, pair_flags, range_links
from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.estimators.graph.config import Calibrate
from coopnav.estimators.protocol import Pair
from coopnav.io.bags import BagWriter, load_topic_map
from coopnav.io.bags.bagfile import bag_format, ros2_directory
from coopnav.io.estimatorfile import estimator_configs_from_file, estimator_configs_to_toml
from coopnav.io.inputs import check_input
from coopnav.io.log import MissionLog, check_log, read_log
from coopnav.io.publish import OutputClaim, claim_output
from coopnav.io.tables import format_csv, format_table
from coopnav.messages import Message, NavSample, StatusReport
from coopnav.pipeline.replay import LogResult, replay_log
from coopnav.plots.render import figure_bytes
from coopnav.plots.smooth import smooth_figure

#: Show a progress bar for logs with more records than this (a few seconds of work).
_PROGRESS_RECORDS = 20_000


def find_pair(log: MissionLog, lv: str | None, fv: str | None) -> Pair:
    """The two vehicles: as given, else the status reports' sender and the other vehicle with DR.

    A log without status reports names its leader in the simulator's scenario
    (``metadata["scenario"]["vehicle"]``, role ``"leader"``), if it has one.

    Args:
        log: The log.
        lv: The leader, if given.
        fv: The follower, if given.

    Returns:
        The pair.

    Raises:
        ConfigError: If a flag names a vehicle without DR in the log, or the log
            does not say and the flags are missing.
    """
    with_dr = sorted({r.vehicle for r in log.records if isinstance(r, NavSample)})
    reporting = sorted({r.vehicle for r in log.records if isinstance(r, StatusReport)})
    # The FV's own DR is what every estimator runs on; the LV may be known by its reports alone.
    for flag, name, found in (("--lv", lv, sorted({*with_dr, *reporting})), ("--fv", fv, with_dr)):
        if name is not None and name not in found:
            raise ConfigError(
                f"{flag} {name!r} is not a vehicle in the log (vehicles {'with DR' if flag == '--fv' else 'found'}: "
                f"{', '.join(found) or 'none'}); give {flag} one of them"
            )
    if lv is None:
        senders = reporting
        if not senders:  # no status reports: the simulator's scenario names its leader
            senders = _scenario_leaders(log)
        if len(senders) != 1:
            links = range_links(log)
            raise ConfigError(f"cannot tell the leader from the log: {_leader_evidence(reporting, senders)}; "
                              f"vehicles with DR: {', '.join(with_dr) or 'none'}; ranges between "
                              f"{links_text(links)}; give {pair_flags(links, with_dr, fv=fv)}")  # fmt: skip
        lv = senders[0]
    if fv is None:
        others = [v for v in with_dr if v != lv]
        if len(others) != 1:
            links = range_links(log)
            raise ConfigError(f"cannot tell the follower from the log: vehicles with DR other than {lv!r}: "
                              f"{', '.join(others) or 'none'}; ranges between {links_text(links)}; "
                              f"give {pair_flags(links, with_dr, lv=lv)}")  # fmt: skip
        fv = others[0]
    return Pair(fv=fv, lv=lv)


def _leader_evidence(reporting: Sequence[str], senders: Sequence[str]) -> str:
    """What the log says of its leader (``senders``: the reporting vehicles, else the scenario's leaders)."""
    if reporting:
        return f"status reports come from {', '.join(reporting)}"
    if senders:
        return f"no status reports, and the scenario names leaders {', '.join(senders)}"
    return "no status reports name it"


def _scenario_leaders(log: MissionLog) -> list[str]:
    scenario = log.metadata.get("scenario")
    vehicles = scenario.get("vehicle") if isinstance(scenario, dict) else None
    if not isinstance(vehicles, list):
        return []
    return sorted({str(v["name"]) for v in vehicles if isinstance(v, dict) and v.get("role") == "leader"})


def _estimators(chosen: Sequence[str] | None, configs: Mapping[str, Any], config_path: Path | None) -> list[str]:
    """The estimators to run: as chosen, else those the config file sets, else ``fg-batch``.

    Raises:
        ConfigError: If the config file sets an estimator that is not run.
    """
    if not chosen:
        return list(configs) or ["fg-batch"]
    names = list(registry.names()) if "all" in chosen else list(dict.fromkeys(chosen))
    idle = [n for n in configs if n not in names]
    if idle:
        raise ConfigError(f"--config {config_path} sets [estimator.{idle[0]}], which --estimator does not run; "
                          f"add --estimator {idle[0]} or remove the table")  # fmt: skip
    return names


def _run_one(records: Sequence[Message], name: str, pair: Pair, config: Any, calibrate: Calibrate | None) -> LogResult:
    show = len(records) > _PROGRESS_RECORDS
    with tqdm(total=len(records), unit="rec", desc=name, disable=None if show else True, file=sys.stderr) as bar:
        return replay_log(records, name, pair, config, progress=lambda n: bar.update(n - bar.n), calibrate=calibrate)


#: The estimators a calibrated batch graph's config is written for (``calibrated.toml``).
_CALIBRATED_FOR = ("fg-batch", "fg-isam2", "fg-fixed-lag")


def table_rows(summaries: Sequence[Mapping[str, object]]) -> list[dict[str, object]]:
    """The comparison table's rows: every summary's fields, ``-`` where one has none.

    A no-op's summary has no error statistics and a ``reason``; the others have no
    ``reason``. The columns are every field in order of first appearance, with the
    reason last (it is the longest).

    Args:
        summaries: :meth:`~coopnav.pipeline.replay.LogResult.summary` of each estimator.

    Returns:
        Rows with the same keys.
    """
    cols = list(dict.fromkeys(k for s in summaries for k in s if k != "reason"))
    if any("reason" in s for s in summaries):
        cols.append("reason")
    return [{c: s.get(c, "-") for c in cols} for s in summaries]


def _correction_rows(r: LogResult) -> list[dict[str, object]]:
    scored = r.correction
    rows: list[dict[str, object]] = []
    k = 0  # index into the scored estimates (those the truth covers)
    for i, e in enumerate(r.estimates):
        nn, ne, _, ee = e.covariance
        row: dict[str, object] = {"t": e.t, "offset_north_m": e.offset_north, "offset_east_m": e.offset_east,
                                  "cov_nn": nn, "cov_ne": ne, "cov_ee": ee, "status": e.status}  # fmt: skip
        if scored is not None:
            # Every row has the truth columns (a CSV has one header); empty where truth does not cover it.
            inside = bool(scored.scored[i])
            row |= {"true_north_m": scored.truth[k, 0] if inside else "",
                    "true_east_m": scored.truth[k, 1] if inside else "",
                    "error_m": scored.errors[k] if inside else ""}  # fmt: skip
            k += inside
        rows.append(row)
    return rows


def _trajectory_rows(r: LogResult) -> list[dict[str, object]]:
    lv, fv = r.lv_track, r.fv_track
    return [{"t": t, "lv_north_m": ln, "lv_east_m": le, "fv_north_m": fn, "fv_east_m": fe}
            for t, ln, le, fn, fe in zip(lv.t, lv.north, lv.east, fv.north, fv.east, strict=True)]  # fmt: skip


def _write_bag(path: Path, r: LogResult, source: Path) -> None:
    meta = {"generator": "coopnav smooth", "source": str(source), "estimator": r.estimator,
            "frame": f"the DR frame of {r.pair.fv!r}"}  # fmt: skip
    estimates = iter(r.estimates)
    pending = next(estimates, None)
    lv, fv = r.lv_track, r.fv_track
    with BagWriter(path, meta) as bag:
        for t, ln, le, fn, fe in zip(lv.t, lv.north, lv.east, fv.north, fv.east, strict=True):
            while pending is not None and pending.t <= t:
                bag.write(pending)
                pending = next(estimates, None)
            heading = speed = 0.0  # positions only: the smoother gives no velocity
            bag.write(NavSample(float(t), r.pair.lv, float(ln), float(le), 0.0, heading, speed))
            bag.write(NavSample(float(t), r.pair.fv, float(fn), float(fe), 0.0, heading, speed))
        for e in [pending, *estimates]:
            if e is not None:
                bag.write(e)


def write_outputs(out: OutputClaim, log: MissionLog, results: Sequence[LogResult]) -> dict[str, Any]:
    """Write every output into the claimed directory at once (staged, then published whole).

    Args:
        out: The output directory, claimed with :func:`~coopnav.io.publish.claim_output`.
        log: The log that was smoothed.
        results: One result per estimator.

    Returns:
        The summary written to ``smooth.json``.

    Raises:
        OutputError: If an output cannot be written; nothing is published then.
    """
    summary = {"log": str(log.path), "pair": dataclasses.asdict(results[0].pair),
               "read_report": log.report.lines(), "estimators": [r.summary() for r in results],
               "configs": {r.estimator: dataclasses.asdict(r.config) for r in results},
               "calibration": {r.estimator: r.calibration.as_dict() for r in results if r.calibration}}  # fmt: skip
    with out.staging() as stage:
        for r in results:
            (stage / r.estimator).mkdir()
            (stage / r.estimator / "corrections.csv").write_text(format_csv(_correction_rows(r)))
            (stage / r.estimator / "trajectories.csv").write_text(format_csv(_trajectory_rows(r)))
            _write_bag(stage / r.estimator / "smoothed.bag", r, log.path)
            if r.calibration is not None:
                tables = estimator_configs_to_toml(dict.fromkeys(_CALIBRATED_FOR, r.calibration.config))
                (stage / r.estimator / "calibrated.toml").write_text(tables)
        (stage / "smooth.json").write_text(json.dumps(summary, indent=2) + "\n")
        (stage / "smooth.png").write_bytes(figure_bytes(smooth_figure(results), "png"))
    return summary


def inputs_of(args: argparse.Namespace) -> list[Path]:
    """Every file and directory ``coopnav smooth`` reads, which ``--out`` must keep clear of.

    A ROS2 bag named by its storage file (``bag/bag.db3``) is its whole directory.

    Args:
        args: Parsed arguments.

    Returns:
        The log (and its bag directory), the config file and the topic map, as given.

    Raises:
        CoopnavError: If the input door (:mod:`coopnav.io.inputs`) refuses one of them:
            they are checked here, before any path is compared with ``--out``.
    """
    log: Path = check_log(args.log)
    for path, what in ((args.config, "estimator config"), (args.topics, "topic map")):
        if path is not None:
            check_input(path, what, ConfigError)
    inputs = [log]
    if bag_format(log) in ("sqlite3", "mcap"):
        inputs.append(log.parent if log.is_file() else ros2_directory(log))
    return inputs + [p for p in (args.config, args.topics) if p is not None]


def run(args: argparse.Namespace) -> int:
    """Smooth the log with each chosen estimator, write the outputs, print the comparison.

    ``--out`` is claimed (locked, checked) before the log is read, so a clash
    is reported at once, not after the smoothing.

    Args:
        args: Parsed arguments.

    Returns:
        0.
    """
    out = args.out or Path(f"smooth-{args.log.stem}")
    with claim_output(out, overwrite=args.overwrite, inputs=inputs_of(args)) as claim:
        log = read_log(args.log, load_topic_map(args.topics) if args.topics else None)
        for line in log.report.lines():
            print(f"coopnav smooth: {line}", file=sys.stderr)
        pair = find_pair(log, args.lv, args.fv)
        check_pair_ranges(log, pair, f"the topic map {args.topics}" if args.topics else "the log's own topic map")
        configs = estimator_configs_from_file(args.config) if args.config else {}
        names = _estimators(args.estimator, configs, args.config)
        results = [_run_one(log.records, name, pair, configs.get(name), args.calibrate) for name in names]
        summary = write_outputs(claim, log, results)
    print(format_table(table_rows(summary["estimators"])), end="")
    print(f"wrote {out}/ (smooth.json, smooth.png, and per estimator corrections.csv, trajectories.csv, smoothed.bag)")
    return 0

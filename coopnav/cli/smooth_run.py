"""What ``coopnav smooth`` does (:mod:`coopnav.cli.smooth` defines its arguments).

The pair it runs on is :mod:`coopnav.cli.smooth_pair`'s; what its files hold,
:mod:`coopnav.cli.smooth_files` and :mod:`coopnav.cli.smooth_summary`; the fleet
view is :mod:`coopnav.cli.smooth_fleet`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from coopnav.cli.pair_check import check_pair_ranges
from coopnav.cli.smooth import DEFAULT_BAG, DEFAULT_BAG_RATE_HZ, BagMode
from coopnav.cli.smooth_files import BAG_NAME, correction_rows, trajectory_columns, write_bag
from coopnav.cli.smooth_fleet import fleet_table, fleet_warnings, run_fleet, wants_fleet
from coopnav.cli.smooth_pair import find_pair
from coopnav.cli.smooth_summary import coverage, gauge, input_digests, log_start, score_use, time_origin
from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.estimators.graph.config import Calibrate
from coopnav.estimators.protocol import Pair
from coopnav.io.bags import TopicMap, load_topic_map
from coopnav.io.bags.bagfile import bag_format, ros2_directory
from coopnav.io.estimatorfile import CALIBRATED_FOR, estimator_configs_from_file, estimator_configs_to_toml
from coopnav.io.inputs import check_input
from coopnav.io.log import MissionLog, check_log, read_log
from coopnav.io.publish import OutputClaim, claim_output
from coopnav.io.tables import format_csv, format_csv_columns, format_table
from coopnav.messages import Message
from coopnav.pipeline.replay import LogResult, replay_log
from coopnav.plots.render import figure_bytes
from coopnav.plots.smooth import DPI, smooth_figure

# find_pair is imported from here by the benchmarks and tests: re-exported.
__all__ = ["find_pair", "inputs_of", "refuse_pair_flags", "run", "table_rows", "write_outputs"]

#: Show a progress bar for logs with more records than this (a few seconds of work).
_PROGRESS_RECORDS = 20_000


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


def write_outputs(
    out: OutputClaim, log: MissionLog, results: Sequence[LogResult], bag: BagMode = DEFAULT_BAG,
    bag_rate_hz: float = DEFAULT_BAG_RATE_HZ, inputs: Mapping[str, Any] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Write every output into the claimed directory at once (staged, then published whole).

    Args:
        out: The output directory, claimed with :func:`~coopnav.io.publish.claim_output`.
        log: The log that was smoothed.
        results: One result per estimator.
        bag: Which ``smoothed.bag`` to write (:mod:`coopnav.cli.smooth_files`).
        bag_rate_hz: The compact bag's rate (Hz).
        inputs: The inputs' digests (:func:`~coopnav.cli.smooth_summary.input_digests`), if known.

    Returns:
        The summary written to ``smooth.json``.

    Raises:
        OutputError: If an output cannot be written; nothing is published then.
    """
    t0 = log_start(log)
    summary = {"log": str(log.path), "pair": dataclasses.asdict(results[0].pair),
               "read_report": log.report.lines(), "estimators": [r.summary() for r in results],
               "configs": {r.estimator: dataclasses.asdict(r.config) for r in results},
               "calibration": {r.estimator: r.calibration.as_dict() for r in results if r.calibration},
               "inputs": inputs, "time": time_origin(t0) | coverage(log, results), "gauge": gauge(results[0], log),
               "score": score_use(log, results),
               "bag": {"mode": bag} | ({"rate_hz": bag_rate_hz} if bag == "compact" else {})}  # fmt: skip
    with out.staging() as stage:
        for r in results:
            (stage / r.estimator).mkdir()
            (stage / r.estimator / "corrections.csv").write_text(format_csv(correction_rows(r, t0)))
            (stage / r.estimator / "trajectories.csv").write_text(format_csv_columns(trajectory_columns(r, t0)))
            write_bag(stage / r.estimator / BAG_NAME, r, log.path, bag, bag_rate_hz)
            if r.calibration is not None:
                tables = estimator_configs_to_toml(dict.fromkeys(CALIBRATED_FOR, r.calibration.config))
                (stage / r.estimator / "calibrated.toml").write_text(tables)
        (stage / "smooth.json").write_text(json.dumps(summary, indent=2) + "\n")
        (stage / "smooth.png").write_bytes(figure_bytes(smooth_figure(results, t0), "png", DPI))
    return summary


def inputs_of(args: argparse.Namespace) -> tuple[list[Path], TopicMap | None]:
    """Every file and directory ``coopnav smooth`` reads, which ``--out`` must keep clear of.

    A ROS2 bag named by its storage file (``bag/bag.db3``) is its whole directory.

    Args:
        args: Parsed arguments.

    Returns:
        The log (and its bag directory), the config file and the topic map, as given, and the
        truth files the map names; and the map, loaded (read once: the log is read with it).

    Raises:
        CoopnavError: If the input door (:mod:`coopnav.io.inputs`) refuses one of them:
            they are checked here, before any path is compared with ``--out``.
    """
    log: Path = check_log(args.log)
    for path, what in ((args.config, "estimator config"), (args.topics, "topic map")):
        if path is not None:
            check_input(path, what, ConfigError)
    inputs = [log]
    ros2 = _ros2_dir(log)
    if ros2 is not None:
        inputs.append(ros2)
    tmap = load_topic_map(args.topics) if args.topics is not None else None
    truth = [f.path for f in tmap.truth_files] if tmap is not None else []
    return inputs + [p for p in (args.config, args.topics) if p is not None] + truth, tmap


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
    bag = args.bag or DEFAULT_BAG
    bag_rate = _bag_rate(args, bag)
    fleet: dict[str, Any] | None = None
    inputs, tmap = inputs_of(args)
    with claim_output(out, overwrite=args.overwrite, inputs=inputs) as claim:
        log = read_log(args.log, tmap)
        for line in log.report.lines():
            print(f"coopnav smooth: {line}", file=sys.stderr)
        truth = tmap.truth_files if tmap is not None else ()
        digests = input_digests(args.log, _ros2_dir(args.log), args.config, args.topics, truth)  # checked by inputs_of
        if wants_fleet(args, log):
            refuse_pair_flags(args)
            fleet = run_fleet(claim, log, digests, args.config, args.calibrate)
        else:
            pair = find_pair(log, args.lv, args.fv)
            check_pair_ranges(log, pair, f"the topic map {args.topics}" if args.topics else "the log's own topic map")
            configs = estimator_configs_from_file(args.config) if args.config else {}
            names = _estimators(args.estimator, configs, args.config)
            results = [_run_one(log.records, name, pair, configs.get(name), args.calibrate) for name in names]
            summary = write_outputs(claim, log, results, bag, bag_rate, digests)
    if fleet is not None:
        for line in fleet_warnings(fleet):
            print(f"coopnav smooth: {line}", file=sys.stderr)
        print(fleet_table(fleet), end="")
        print(
            f"wrote {out}/ (fleet.json, per vehicle tracks/<vehicle>.csv and .tum, per ranged pair pairs/<a>~<b>.csv)"
        )
        return 0
    print(format_table(table_rows(summary["estimators"])), end="")
    files = "corrections.csv, trajectories.csv" + ("" if bag == "none" else f", {BAG_NAME} ({bag})")
    print(f"wrote {out}/ (smooth.json, smooth.png, and per estimator {files})")
    return 0


def refuse_pair_flags(args: argparse.Namespace) -> None:
    """The fleet view has one smoother and writes no bag: flags of the pair view are refused, not ignored.

    (``--config`` and ``--calibrate`` apply to both: in the fleet view they set the one graph.)

    Raises:
        ConfigError: Naming the first such flag given.
    """
    given = {"--estimator": args.estimator, "--bag": args.bag, "--bag-rate": args.bag_rate}
    for flag, value in given.items():
        if value is not None:
            raise ConfigError(
                f"{flag} applies to the pair view, but this run smooths the whole fleet (one factor graph of "
                f"every vehicle); remove {flag}, or give --lv and --fv to compare estimators on a pair"
            )


def _bag_rate(args: argparse.Namespace, bag: str) -> float:
    """``--bag-rate``, which only a compact bag has (default :data:`DEFAULT_BAG_RATE_HZ`).

    Raises:
        ConfigError: If it is given with another ``--bag``.
    """
    if args.bag_rate is None:
        return DEFAULT_BAG_RATE_HZ
    if bag != "compact":
        raise ConfigError(f"--bag-rate {args.bag_rate:g} applies to --bag compact only (not --bag {bag}); "
                          "remove --bag-rate or give --bag compact")  # fmt: skip
    return float(args.bag_rate)


def _ros2_dir(log: Path) -> Path | None:
    """The ROS2 bag directory a log is (named by the directory or by its storage file), else ``None``."""
    if bag_format(log) not in ("sqlite3", "mcap"):
        return None
    return log.parent if log.is_file() else ros2_directory(log)

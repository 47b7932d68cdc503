"""``coopnav sim SCENARIO.toml --out DIR``: run a scenario, write its mission log and reports.

The log is a ROS1 bag by default (``--format bag``): one file, like the JSONL
log it replaces, that carries its own message definitions, metadata and topic
map, so any ROS tool (rosbag, rqt_bag, Foxglove, rosbags) opens it without
coopnav's packages and ``rosbags-convert`` turns it into a ROS2 bag. ``db3``
and ``mcap`` write a ROS2 bag directory ``DIR/mission/`` instead, and
``jsonl`` the plain-text mission log. A bag is never overwritten: run into a
fresh ``--out`` (the JSONL log, as before, is replaced).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any, Literal, get_args

from tqdm import tqdm

from coopnav import validate
from coopnav.errors import ConfigError, OutputError
from coopnav.io.atomic import staged_directory
from coopnav.io.bags import BagWriter
from coopnav.io.bags.bagfile import ros2_directory
from coopnav.io.missionlog import MissionLogWriter
from coopnav.io.tables import format_csv, format_table
from sim.engine import Simulation
from sim.report import ReportCollector
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

LOG_STEM = "mission"
LogFormat = Literal["bag", "db3", "mcap", "jsonl"]
LOG_FORMATS: tuple[LogFormat, ...] = get_args(LogFormat)
DEFAULT_FORMAT: LogFormat = "bag"


def log_path(out_dir: Path, log_format: LogFormat) -> Path:
    """What the log becomes in the output directory.

    Args:
        out_dir: The output directory.
        log_format: The format.

    Returns:
        ``DIR/mission.bag`` or ``DIR/mission.jsonl``, or the ROS2 bag directory ``DIR/mission``.
    """
    name = out_dir / f"{LOG_STEM}.{log_format}"
    return ros2_directory(name) if log_format in ("db3", "mcap") else name


def _scenario_path(text: str) -> Path:
    p = Path(text)
    if not p.exists() and (SCENARIOS_DIR / text).exists():
        return SCENARIOS_DIR / text  # a bundled scenario by name
    if not p.exists() and (SCENARIOS_DIR / f"{text}.toml").exists():
        return SCENARIOS_DIR / f"{text}.toml"
    return p


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``sim`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    bundled = ", ".join(sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml")))
    p = subparsers.add_parser(
        "sim",
        help="simulate a scenario: vehicles, DR error, acoustic channel; write a mission log",
        description=f"Run a scenario file (or a bundled one by name: {bundled}).",
    )
    p.add_argument("scenario", type=_scenario_path, metavar="SCENARIO.toml")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (log, reports, summary)")

    def seed(text: str) -> int:
        try:
            return validate.int_at_least("--seed", int(text), 0)
        except (ValueError, ConfigError) as exc:
            raise argparse.ArgumentTypeError(f"--seed={text!r} must be an integer >= 0") from exc

    def duration(text: str) -> float:
        try:
            return validate.positive("--duration", float(text), "s")
        except (ValueError, ConfigError) as exc:
            raise argparse.ArgumentTypeError(f"--duration={text!r} must be a number of seconds > 0") from exc

    p.add_argument(
        "--format", dest="log_format", choices=LOG_FORMATS, default=DEFAULT_FORMAT,
        help=f"mission log format (default {DEFAULT_FORMAT}: a ROS1 bag; db3/mcap: a ROS2 bag directory)",
    )  # fmt: skip
    p.add_argument("--seed", type=seed, default=None, help="override the scenario's seed")
    p.add_argument("--duration", type=duration, default=None, metavar="S", help="override the duration (s)")
    p.set_defaults(handler=run)


def simulate(
    scenario: Scenario, out_dir: Path, show_progress: bool = True, log_format: LogFormat = "bag"
) -> dict[str, Any]:
    """Run a scenario and write the mission log, one CSV report per vehicle and ``summary.json``.

    Args:
        scenario: The scenario (seed and duration applied).
        out_dir: The output directory; its files appear only when all are complete.
        show_progress: Show a progress bar on stderr (when it is a terminal).
        log_format: The log's format (see :func:`log_path`), the command line's default.

    Returns:
        The summary.

    Raises:
        OutputError: If a bag log already exists there (checked before simulating).
    """
    sim = Simulation(scenario)
    reports = ReportCollector()
    scen = dataclasses.asdict(scenario)
    meta: dict[str, Any] = {"generator": "coopnav sim", "scenario": scen, "seed": scenario.simulation.seed}
    final = log_path(out_dir, log_format)
    if log_format != "jsonl" and final.exists():
        raise OutputError(f"{final} exists; coopnav never overwrites a bag: remove it or choose another --out")
    started = time.perf_counter()
    name = f"{LOG_STEM}.{log_format}"
    with staged_directory(out_dir) as stage, _writer(stage / name, log_format, meta) as log:
        total = scenario.simulation.duration_s
        with tqdm(total=round(total), unit="sim s", disable=None if show_progress else True, file=sys.stderr) as bar:
            summaries = sim.run(log.write, lambda t: bar.update(round(t) - bar.n), reports.tick)
        wall = time.perf_counter() - started
        vehicles = {s.name: dataclasses.asdict(s) for s in summaries}
        log.metadata["vehicles"] = vehicles
        summary = {
            "scenario": scenario.name, "seed": scenario.simulation.seed, "sim_seconds": total, "wall_s": wall,
            "realtime_factor": total / wall if wall > 0 else float("inf"), "records": log.count,
            "comms": dict(sorted(sim.channel.counts.items())), "vehicles": vehicles,
        }  # fmt: skip
        for name, rows in reports.rows.items():
            (stage / f"report_{name}.csv").write_text(format_csv(rows))
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _writer(path: Path, log_format: LogFormat, meta: dict[str, Any]) -> MissionLogWriter | BagWriter:
    return MissionLogWriter(path, meta) if log_format == "jsonl" else BagWriter(path, meta)


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav sim``.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    scenario = load_scenario(args.scenario).with_overrides(seed=args.seed, duration_s=args.duration)
    summary = simulate(scenario, args.out, log_format=args.log_format)
    rows = [
        {"vehicle": name, "distance_m": v["distance_m"], "dr_error_m": v["dr_error_m"],
         "rate_percent_dt": v["error_rate_percent_dt"], "configured_percent_dt": v["configured_rate_percent_dt"]}
        for name, v in summary["vehicles"].items()
    ]  # fmt: skip
    sys.stdout.write(format_table(rows))
    sys.stdout.write(
        f"{summary['records']} records, {summary['sim_seconds']:.0f} s simulated in {summary['wall_s']:.2f} s "
        f"({summary['realtime_factor']:.0f}x real time); wrote {log_path(args.out, args.log_format)}\n"
    )
    return 0

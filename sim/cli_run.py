"""What ``coopnav sim`` does (:mod:`sim.cli` defines its arguments): run a scenario, write its outputs."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from coopnav.io.bags import BagWriter
from coopnav.io.bags.bagfile import ros2_directory
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.io.publish import claim_output
from coopnav.io.tables import format_csv, format_table
from sim.cli import LogFormat
from sim.engine import Simulation
from sim.report import ReportCollector
from sim.scenario import Scenario, load_scenario

LOG_STEM = "mission"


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


def simulate(
    scenario: Scenario,
    out_dir: Path,
    show_progress: bool = True,
    log_format: LogFormat = "bag",
    overwrite: bool = False,
) -> dict[str, Any]:
    """Run a scenario and write the mission log, one CSV report per vehicle and ``summary.json``.

    Args:
        scenario: The scenario (seed and duration applied).
        out_dir: The output directory; it appears only when all its files are complete.
        show_progress: Show a progress bar on stderr (when it is a terminal).
        log_format: The log's format (see :func:`log_path`), the command line's default.
        overwrite: Replace an existing non-empty ``out_dir`` whole.

    Returns:
        The summary.

    Raises:
        OutputError: If ``out_dir`` is taken (see :func:`~coopnav.io.publish.claim_output`;
            checked before simulating) or cannot be written.
    """
    sim = Simulation(scenario)
    reports = ReportCollector()
    scen = scenario.as_metadata()
    meta: dict[str, Any] = {"generator": "coopnav sim", "scenario": scen, "seed": scenario.simulation.seed}
    started = time.perf_counter()
    name = f"{LOG_STEM}.{log_format}"
    with (
        claim_output(out_dir, overwrite=overwrite) as claim,
        claim.staging() as stage,
        _writer(stage / name, log_format, meta) as log,
    ):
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
    """Run ``coopnav sim``: simulate, write the outputs, print each vehicle's DR error.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    scenario = load_scenario(args.scenario).with_overrides(seed=args.seed, duration_s=args.duration)
    summary = simulate(scenario, args.out, log_format=args.log_format, overwrite=args.overwrite)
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

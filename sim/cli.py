"""``coopnav sim SCENARIO.toml --out DIR``: run a scenario, write its mission log and reports."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from coopnav import validate
from coopnav.errors import ConfigError
from coopnav.io.atomic import staged_directory
from coopnav.io.missionlog import MissionLogWriter
from coopnav.io.tables import format_csv, format_table
from sim.engine import Simulation
from sim.report import ReportCollector
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

LOG_NAME = "mission.jsonl"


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

    p.add_argument("--seed", type=seed, default=None, help="override the scenario's seed")
    p.add_argument("--duration", type=duration, default=None, metavar="S", help="override the duration (s)")
    p.set_defaults(handler=run)


def simulate(scenario: Scenario, out_dir: Path, show_progress: bool = True) -> dict[str, Any]:
    """Run a scenario and write ``mission.jsonl``, one CSV report per vehicle and ``summary.json``.

    Args:
        scenario: The scenario (seed and duration applied).
        out_dir: The output directory; its files appear only when all are complete.
        show_progress: Show a progress bar on stderr (when it is a terminal).

    Returns:
        The summary.
    """
    sim = Simulation(scenario)
    reports = ReportCollector()
    scen = dataclasses.asdict(scenario)
    meta: dict[str, Any] = {"generator": "coopnav sim", "scenario": scen, "seed": scenario.simulation.seed}
    started = time.perf_counter()
    with staged_directory(out_dir) as stage, MissionLogWriter(stage / LOG_NAME, meta) as log:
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


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav sim``.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    scenario = load_scenario(args.scenario).with_overrides(seed=args.seed, duration_s=args.duration)
    summary = simulate(scenario, args.out)
    rows = [
        {"vehicle": name, "distance_m": v["distance_m"], "dr_error_m": v["dr_error_m"],
         "rate_percent_dt": v["error_rate_percent_dt"], "configured_percent_dt": v["configured_rate_percent_dt"]}
        for name, v in summary["vehicles"].items()
    ]  # fmt: skip
    sys.stdout.write(format_table(rows))
    sys.stdout.write(
        f"{summary['records']} records, {summary['sim_seconds']:.0f} s simulated in {summary['wall_s']:.2f} s "
        f"({summary['realtime_factor']:.0f}x real time); wrote {args.out}/{LOG_NAME}\n"
    )
    return 0

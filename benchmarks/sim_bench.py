"""``coopnav bench sim``: speed and memory of the simulator on the 2 h two-vehicle scenario.

The timed run is the whole ``coopnav sim`` job (simulation, the mission log as
a ROS1 bag (the command's default) and reports written to a temporary directory). Peak memory is the maximum resident
set size of a separate process that does the same run, so the number is the
simulator's, not this process's imports and earlier work.
"""

from __future__ import annotations

import json
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.memory import peak_rss_mb, run_child
from benchmarks.options import BenchOptions
from coopnav.io.atomic import atomic_write_text
from sim.cli_run import log_path, simulate
from sim.scenario import SCENARIOS_DIR, load_scenario

SCENARIO = SCENARIOS_DIR / "long-drift.toml"
RESULT = "sim.json"
#: The goal of the simulator issue: 1000x real time or faster on this 2-core machine.
GOAL_REALTIME_FACTOR = 1000.0
_KIB_PER_MIB = 1024.0


def _timed_run() -> dict[str, Any]:
    scenario = load_scenario(SCENARIO)
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        summary = simulate(scenario, Path(tmp), show_progress=False, log_format="bag")
        wall = time.perf_counter() - started
        log_mb = log_path(Path(tmp), "bag").stat().st_size / _KIB_PER_MIB**2
    return {"wall_s": wall, "records": summary["records"], "log_mb": log_mb}


def child() -> None:
    """Entry point of the memory-measuring process: run once, print the peak RSS (MiB)."""
    _timed_run()
    print(json.dumps({"peak_mb": peak_rss_mb()}))


def measure() -> dict[str, Any]:
    """Time one run here and measure peak memory in a fresh process.

    Returns:
        ``realtime_factor``, ``peak_mb``, ``sim_seconds``, ``wall_s`` and context.
    """
    sim_seconds = load_scenario(SCENARIO).simulation.duration_s
    timed = _timed_run()
    peak = run_child("from benchmarks.sim_bench import child; child()")["peak_mb"]
    return {
        "realtime_factor": sim_seconds / timed["wall_s"],
        "peak_mb": peak,
        "sim_seconds": sim_seconds,
        "wall_s": timed["wall_s"],
        "scenario": SCENARIO.name,
        "records": timed["records"],
        "log_mb": timed["log_mb"],
        "goal_realtime_factor": GOAL_REALTIME_FACTOR,
        "environment": {"python": platform.python_version(), "machine": platform.machine()},
    }


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure and write ``sim.json``.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options; unused (one timed run, one measuring process).

    Returns:
        0 when the real-time goal is met, 1 otherwise.
    """
    results = measure()
    atomic_write_text(out_dir / RESULT, json.dumps(results, indent=2) + "\n")
    print(
        f"sim: {results['sim_seconds']:.0f} s simulated in {results['wall_s']:.2f} s "
        f"({results['realtime_factor']:.0f}x real time, goal {GOAL_REALTIME_FACTOR:.0f}x), "
        f"peak {results['peak_mb']:.0f} MB; wrote {out_dir / RESULT}"
    )
    return 0 if results["realtime_factor"] >= GOAL_REALTIME_FACTOR else 1

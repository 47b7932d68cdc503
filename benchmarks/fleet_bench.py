"""``coopnav bench fleet``: eight AUVs ranging to each other for 6 h, smoothed together in one batch graph.

The bundled ``fleet-8`` scenario is simulated (8 vehicles, ranges between every
pair over one TDMA-scheduled channel), and its whole log (every vehicle's DR and
every range) is smoothed by :func:`coopnav.pipeline.fleet.smooth_fleet`: a batch
fleet factor graph. The 2-vehicle case is the same scenario with only
:data:`PAIR` kept, so their ranging frame is two slots and the pair is ranged
far more often than any pair of the eight.

Timed (the goal: 60 s or less for the 8-vehicle 6 h smoothing): reading the log
into the graph, its batch solve, and every vehicle's track at each of its DR
samples. Peak memory is the maximum resident set size of a fresh process that
loads the pickled records and smooths them (so not this process's simulation).
Scored per vehicle against ground truth at every DR sample inside its truth's
time span (:mod:`coopnav.eval`; samples after a vehicle's truth ends are not
scored, and are counted as ``unscored``): DR, the smoothed
track raw, and after one SE(2) alignment of the whole fleet (the gauge: ranges
between vehicles do not see a common rotation or translation; the origin
priors fix them). Writes ``fleet.json`` and ``fleet.md`` together.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import platform
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.memory import peak_rss_mb, run_child
from benchmarks.options import BenchOptions
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_table
from coopnav.messages import Message, RangeMeasurement
from coopnav.pipeline.fleet import FleetResult, fleet_config, smooth_fleet
from sim.engine import Simulation
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

SCENARIO = SCENARIOS_DIR / "fleet-8.toml"
#: The 2-vehicle case: one vehicle of each group (north-south and east-west lines), which cross.
PAIR = ("auv1", "auv5")
#: The issue's goal for the 8-vehicle, 6 h batch smoothing (s).
GOAL_S = 60.0


def simulate(scenario: Scenario) -> list[Message]:
    """Every record of one simulated mission, in time order."""
    records: list[Message] = []
    Simulation(scenario).run(records.append)
    return records


def _case(scenario: Scenario, records: Sequence[Message], result: FleetResult) -> dict[str, Any]:
    pairs = {tuple(sorted((r.src, r.dst))) for r in records if isinstance(r, RangeMeasurement)}
    plans = scenario.ranging_plans()
    align = result.alignment
    return {
        "vehicles": len(scenario.vehicle),
        "sim_seconds": scenario.simulation.duration_s,
        "ping_period_s": plans[0].period_s,
        "pairs_ranged": len(pairs),
        "ranges_in_log": result.ranges_in_log,
        "ranges_used": result.ranges_used,
        "poses": result.keyframes,
        "dr_samples": sum(len(t.t) for t in result.trajectories.values()),
        "build_s": result.build_s,
        "solve_s": result.solve_s,
        "wall_s": result.wall_s,
        "alignment": None if align is None else {
            "theta_deg": math.degrees(align.theta), "t_north_m": align.t_north, "t_east_m": align.t_east,
        },
        "per_vehicle": {v: s.as_dict() for v, s in result.scores.items()},
    }  # fmt: skip


def child(path: str) -> None:
    """Entry point of the memory-measuring process: load the pickled log, smooth it, print peak RSS (MiB).

    Args:
        path: The pickled records.
    """
    with Path(path).open("rb") as f:
        records = pickle.load(f)  # our own file, written a moment ago
    loaded = peak_rss_mb()
    result = smooth_fleet(records, fleet_config())
    peak = peak_rss_mb()
    print(json.dumps({"peak_mb": peak, "log_loaded_mb": loaded, "wall_s": result.wall_s}))


def _peak_memory(records: Sequence[Message]) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "records.pickle"
        with path.open("wb") as f:
            pickle.dump(list(records), f)
        return run_child(f"from benchmarks.fleet_bench import child; child({str(path)!r})")


def measure(duration_s: float | None = None) -> dict[str, Any]:
    """Simulate and smooth the fleet and the pair, and measure the fleet's peak memory.

    Args:
        duration_s: Shorten the mission (smoke runs); default the scenario's 6 h.

    Returns:
        The numbers (see the module docstring).
    """
    load_before = os.getloadavg()
    fleet = load_scenario(SCENARIO).with_overrides(duration_s=duration_s)
    cases: dict[str, dict[str, Any]] = {}
    memory: dict[str, float] = {}
    for name, scenario in (("fleet-8", fleet), ("pair", fleet.subset(PAIR))):
        sim_started = time.perf_counter()
        records = simulate(scenario)
        sim_s = time.perf_counter() - sim_started
        result = smooth_fleet(records, fleet_config())
        cases[name] = _case(scenario, records, result) | {"sim_wall_s": sim_s}
        if name == "fleet-8":
            memory = _peak_memory(records)
        del records
    cases["fleet-8"] |= {"peak_mb": memory["peak_mb"], "log_loaded_mb": memory["log_loaded_mb"],
                         "child_wall_s": memory["wall_s"]}  # fmt: skip
    return {
        "scenario": SCENARIO.name,
        "goal_s": GOAL_S,
        "cases": cases,
        "graph": {k: v for k, v in dataclasses.asdict(fleet_config()).items() if k != "beacons"},
        "load_average": {"before": list(load_before), "after": list(os.getloadavg())},
        "environment": {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count()},
    }


def _rows(case: dict[str, Any]) -> list[dict[str, Any]]:
    cols = ("unscored", "dr_rmse_m", "dr_max_m", "raw_rmse_m", "raw_max_m", "aligned_rmse_m", "aligned_max_m")
    return [{"vehicle": v, **{c: s[c] for c in cols}} for v, s in case["per_vehicle"].items()]


def markdown(results: dict[str, Any]) -> str:
    """``fleet.md``: the goal, both cases' tables, and how the graph was made fast enough."""
    fleet, pair = results["cases"]["fleet-8"], results["cases"]["pair"]
    verdict = "met" if fleet["wall_s"] <= results["goal_s"] else "NOT met"
    load = results["load_average"]
    summary = [
        {"case": name, "vehicles": c["vehicles"], "hours": c["sim_seconds"] / 3600.0, "pairs": c["pairs_ranged"],
         "ranges": c["ranges_used"], "poses": c["poses"], "dr_samples": c["dr_samples"], "build_s": c["build_s"],
         "solve_s": c["solve_s"], "wall_s": c["wall_s"]}
        for name, c in results["cases"].items()
    ]  # fmt: skip
    lines = [
        "# Fleet: 8 AUVs ranging to each other for 6 h, smoothed in one batch factor graph",
        "",
        f"`coopnav bench fleet` on `{results['scenario']}`. Goal: the 8-vehicle 6 h smoothing in "
        f"{results['goal_s']:.0f} s or less: **{verdict}** ({fleet['wall_s']:.1f} s: {fleet['build_s']:.1f} s "
        f"reading the log into the graph with its incremental start, {fleet['solve_s']:.1f} s batch solve, the "
        f"rest every vehicle's track at each of its DR samples). Peak memory {fleet['peak_mb']:.0f} MB, the "
        f"maximum resident set of a fresh process that loads the pickled records and smooths them; it had "
        f"reached {fleet['log_loaded_mb']:.0f} MB (imports included) just loading them. Load average "
        f"{load['before'][0]:.2f} before, {load['after'][0]:.2f} after, on {results['environment']['cpus']} CPUs "
        "shared with other jobs. Numbers in `fleet.json`.",
        "",
        "```", format_table(summary).rstrip(), "```",
        "",
        "## Per vehicle: position error against ground truth at every DR sample inside its truth's span (m)",
        "",
        "`unscored`: DR samples after the vehicle's truth ends, left out (truth is not held past its end). "
        "`raw`: in the frame the origin priors give; `aligned`: after the one SE(2) transform of the whole "
        "fleet that fits the truth best (rotation "
        f"{fleet['alignment']['theta_deg']:.3f} deg, shift ({fleet['alignment']['t_north_m']:.2f}, "
        f"{fleet['alignment']['t_east_m']:.2f}) m for the eight).",
        "",
        "Eight vehicles:",
        "",
        "```", format_table(_rows(fleet)).rstrip(), "```",
        "",
        f"The same scenario with two vehicles ({', '.join(PAIR)}), ranging each other every "
        f"{pair['ping_period_s']:.2f} s each (the eight: every {fleet['ping_period_s']:.2f} s, to each of seven "
        "in turn):",
        "",
        "```", format_table(_rows(pair)).rstrip(), "```",
        "",
        "The pair's DR differs from the same two vehicles' in the fleet: one generator draws every vehicle's "
        "sensor noise and the channel's losses in turn, so with fewer vehicles the draws fall differently.",
        "",
    ]  # fmt: skip
    return "\n".join(lines + _NOTES) + "\n"


_NOTES = [
    "## What was done for the time",
    "",
    "Keyframes are the fleet graph's own: a node per vehicle at its origin and at each range it takes part "
    "in, nowhere else, so the 6 h graph has about two poses per range, not one per DR sample. The batch "
    "solve is Levenberg-Marquardt over the whole graph started from an incremental (iSAM2) solution, which "
    "follows the drift as it grows (raw DR as the start falls into wrong minima). That start was the "
    "cost: with the graph's default of one iSAM2 update per range, the 6 h log had not finished after more "
    "than 4 minutes (stopped). `coopnav.pipeline.fleet` updates iSAM2 every 100 ranges instead (the start "
    "only has to follow drift that moves a few metres over a hundred ranges); the batch answer is the "
    "minimum of the same graph either way. QR factorisation (the default; without absolute anchors hours "
    "of nearly rigid odometry are ill-conditioned).",
    "",
    "## The gauge",
    "",
    "Ranges between vehicles see only the fleet's shape. Its common rotation and translation are held by "
    "each vehicle's origin prior (1 m, 3 deg at its DR start, its true start in the simulator), so the raw "
    "error includes how far the priors let the whole fleet turn and slide; the aligned error is the shape "
    "alone. Eight vehicles' priors hold the gauge better than two: the pair's common rotation rests on two "
    "origins only.",
]


def write(results: dict[str, Any], out_dir: Path) -> None:
    """Write ``fleet.json`` and ``fleet.md`` together."""
    with staged_files(out_dir) as stage:
        (stage / "fleet.json").write_text(json.dumps(results, indent=2) + "\n")
        (stage / "fleet.md").write_text(markdown(results))


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Run the benchmark and write its results.

    Args:
        out_dir: The results directory.
        options: The command line's options (unused: one mission, nothing to spread over workers;
            the signature every runner of :data:`benchmarks.cli.BENCHMARKS` has).

    Returns:
        0 when the 8-vehicle smoothing meets the time goal, 1 otherwise.
    """
    results = measure()
    write(results, out_dir)
    fleet = results["cases"]["fleet-8"]
    print(
        f"fleet: 8 vehicles, {fleet['sim_seconds'] / 3600.0:.0f} h, {fleet['ranges_used']} ranges, "
        f"{fleet['poses']} poses smoothed in {fleet['wall_s']:.1f} s (goal {GOAL_S:.0f} s), "
        f"peak {fleet['peak_mb']:.0f} MB; wrote {out_dir / 'fleet.json'}"
    )
    return 0 if fleet["wall_s"] <= GOAL_S else 1

"""``coopnav bench fleet``: eight AUVs ranging to each other for 6 h, smoothed together in one batch graph.

The bundled ``fleet-8`` scenario is simulated (8 vehicles, ranges between every
pair over one TDMA-scheduled channel) and written as the bag ``coopnav sim``
writes; that log is smoothed through the user's path, ``coopnav smooth LOG
--fleet`` (:func:`coopnav.cli.main.main`: the bag read back, every vehicle's DR
and every range in one batch fleet factor graph,
:func:`coopnav.pipeline.fleet.smooth_fleet`, and every output written), and the
numbers are read from the ``fleet.json`` it writes. The 2-vehicle case is the same scenario with only
:data:`PAIR` kept, so their ranging frame is two slots and the pair is ranged
far more often than any pair of the eight.

Timed (the goal: 60 s or less for the 8-vehicle 6 h smoothing): reading the log
into the graph, its batch solve, and every vehicle's track at each of its DR
samples (``wall_s``); the whole command, reading the bag and writing every file
with the pair tracks included, is ``cli_wall_s``. Peak memory is the maximum
resident set size of a fresh process that reads the bag and runs the command's
fleet path on it (:func:`coopnav.cli.smooth_fleet.run_fleet`; so not this
process's simulation).
Scored per vehicle against ground truth at every DR sample inside its truth's
time span (:mod:`coopnav.eval`; samples after a vehicle's truth ends are not
scored, and are counted as ``unscored``): DR, the smoothed
track raw, and after one SE(2) alignment of the whole fleet (the gauge: ranges
between vehicles do not see a common rotation or translation; the origin
priors fix them). Writes ``fleet.json`` and ``fleet.md`` together.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks.memory import peak_rss_mb, run_child
from benchmarks.options import BenchOptions
from benchmarks.published import stage_json_md
from coopnav.cli.main import main
from coopnav.cli.smooth_fleet import run_fleet
from coopnav.cli.smooth_summary import input_digests
from coopnav.io.log import read_log
from coopnav.io.publish import claim_output, staged_files
from coopnav.io.tables import format_table
from coopnav.pipeline.fleet import fleet_config
from sim.cli_run import log_path, simulate
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

SCENARIO = SCENARIOS_DIR / "fleet-8.toml"
#: The 2-vehicle case: one vehicle of each group (north-south and east-west lines), which cross.
PAIR = ("auv1", "auv5")
#: The issue's goal for the 8-vehicle, 6 h batch smoothing (s).
GOAL_S = 60.0


def simulated_log(scenario: Scenario, out_dir: Path) -> tuple[Path, float]:
    """Simulate one mission and write its log as ``coopnav sim`` does (a ROS1 bag); the log and the time taken."""
    started = time.perf_counter()
    simulate(scenario, out_dir, show_progress=False, log_format="bag")
    return log_path(out_dir, "bag"), time.perf_counter() - started


def smooth_through_cli(log: Path, out_dir: Path) -> tuple[dict[str, Any], float]:
    """``coopnav smooth LOG --fleet --out OUT``, as a user runs it; its ``fleet.json`` and the command's wall time.

    Raises:
        RuntimeError: If the command fails (its one-line error is on stderr).
    """
    started = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):  # the score table: the bench prints its own
        code = main(["smooth", str(log), "--fleet", "--out", str(out_dir)])
    if code != 0:
        raise RuntimeError(f"coopnav smooth {log} --fleet failed ({code}); see its error above")
    summary: dict[str, Any] = json.loads((out_dir / "fleet.json").read_text(encoding="utf-8"))
    return summary, time.perf_counter() - started


def _scales(scenario: Scenario, summary: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per vehicle its odometry scale error as the fleet batch estimated it (with its sigma) and the simulator's."""
    true = {v.name: v.nav_error.speed_scale_error for v in scenario.vehicle}
    return {v: {"scale_est": got["value"], "scale_sigma": got["sigma"], "scale_true": true[v]}
            for v, got in summary.get("odometry_scales", {}).items()}  # fmt: skip


def _case(scenario: Scenario, summary: dict[str, Any]) -> dict[str, Any]:
    plans = scenario.ranging_plans()
    align = summary["alignment"]
    scales = _scales(scenario, summary)
    return {
        "vehicles": len(scenario.vehicle),
        "sim_seconds": scenario.simulation.duration_s,
        "ping_period_s": plans[0].period_s,
        "pairs_ranged": len(summary["pairs"]["links"]),
        "ranges_in_log": summary["ranges_in_log"],
        "ranges_used": summary["ranges_used"],
        "poses": summary["keyframes"],
        "dr_samples": summary["dr_samples"],
        "build_s": summary["build_s"],
        "solve_s": summary["solve_s"],
        "wall_s": summary["wall_s"],
        "pairs_s": summary["pairs_s"],
        "alignment": None if align is None else {
            "theta_deg": math.degrees(align["rotation_rad"]), "t_north_m": align["north_m"],
            "t_east_m": align["east_m"],
        },
        "per_vehicle": {s["vehicle"]: s | scales.get(s["vehicle"], {}) for s in summary["scores"]},
    }  # fmt: skip


def child(log: str, out_dir: str) -> None:
    """Entry point of the memory-measuring process: read the bag, run the fleet path on it, print peak RSS (MiB).

    Args:
        log: The simulated bag.
        out_dir: Where the fleet path writes (a new directory).
    """
    path = Path(log)
    mission = read_log(path)
    loaded = peak_rss_mb()
    with claim_output(Path(out_dir), overwrite=False, inputs=[path]) as claim:
        summary = run_fleet(claim, mission, input_digests(path, None, None, None))
    peak = peak_rss_mb()
    print(json.dumps({"peak_mb": peak, "log_loaded_mb": loaded, "wall_s": summary["wall_s"]}))


def _peak_memory(log: Path, out_dir: Path) -> dict[str, float]:
    return run_child(f"from benchmarks.fleet_bench import child; child({str(log)!r}, {str(out_dir)!r})")


def measure(duration_s: float | None = None) -> dict[str, Any]:
    """Simulate the fleet and the pair as bags, smooth each through ``coopnav smooth --fleet``, measure the peak memory.

    Args:
        duration_s: Shorten the mission (smoke runs); default the scenario's 6 h.

    Returns:
        The numbers (see the module docstring).
    """
    load_before = os.getloadavg()
    fleet = load_scenario(SCENARIO).with_overrides(duration_s=duration_s)
    cases: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="coopnav-fleet-bench-") as tmp:
        root = Path(tmp)
        for name, scenario in (("fleet-8", fleet), ("pair", fleet.subset(PAIR))):
            log, sim_s = simulated_log(scenario, root / name / "sim")
            summary, cli_s = smooth_through_cli(log, root / name / "smoothed")
            cases[name] = _case(scenario, summary) | {"sim_wall_s": sim_s, "cli_wall_s": cli_s}
        memory = _peak_memory(root / "fleet-8" / "sim" / log.name, root / "fleet-8" / "child")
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
    pct = {"scale_est": "scale_%", "scale_sigma": "scale_sd_%", "scale_true": "true_scale_%"}
    return [{"vehicle": v, **{c: s[c] for c in cols}, **{n: 100.0 * s[k] for k, n in pct.items() if k in s}}
            for v, s in case["per_vehicle"].items()]  # fmt: skip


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
        f"maximum resident set of a fresh process that reads the bag and runs `coopnav smooth --fleet`'s path on "
        f"it; it had reached {fleet['log_loaded_mb']:.0f} MB (imports included) just reading it. The whole "
        f"command (`coopnav smooth LOG --fleet`: reading the bag, smoothing, every vehicle's and pair's track "
        f"written) took {fleet['cli_wall_s']:.1f} s, {fleet['pairs_s']:.1f} s of it the pair tracks. Load average "
        f"{load['before'][0]:.2f} before, {load['after'][0]:.2f} after, on {results['environment']['cpus']} CPUs "
        "shared with other jobs. Numbers in `fleet.json`.",
        "",
        "```", format_table(summary).rstrip(), "```",
        "",
        "## Per vehicle: position error against ground truth at every DR sample inside its truth's span (m)",
        "",
        "`unscored`: DR samples after the vehicle's truth ends, left out (truth is not held past its end). "
        "`scale_%` and `scale_sd_%`: the vehicle's odometry scale error (its DR distance over the true one, "
        "minus 1) as the batch found it in a joint solve at its end (then held), and its one-sigma; "
        "`true_scale_%`: the simulator's speed-log error (the DR also has a compass-bias walk and sensor noise). "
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
    "solve (`coopnav.estimators.graph.solvers.BatchSolver`) is Levenberg-Marquardt over the whole graph, "
    "re-solved while the graph is built after each of the first ten ranges and then whenever the ranges "
    "have doubled, so each new node starts from its predecessor's latest solution (raw DR as the start "
    "falls into wrong minima) at about twice the final solve's cost in all. (An iSAM2 update per range as "
    "the start had not finished the 6 h log after more than 4 minutes.) QR factorisation (the default; "
    "without absolute anchors hours of nearly rigid odometry are ill-conditioned).",
    "",
    "## The gauge",
    "",
    "Ranges between vehicles see only the fleet's shape. Its common translation and rotation are held by "
    "the gauge vehicle's origin prior (1 m and its 3 deg compass prior at its DR start, its true start in "
    "the simulator); every other vehicle's origin is an unknown initial offset from it (100 m, "
    "`prior.offset_sigma_m`) with its own compass prior. So the raw error includes how far those priors "
    "let the whole fleet turn and slide about the gauge; the aligned error is the shape alone, which is "
    "what the ranges determine.",
]


def write(results: dict[str, Any], out_dir: Path) -> None:
    """Write ``fleet.json`` and ``fleet.md`` together."""
    with staged_files(out_dir) as stage:
        stage_json_md(stage, "fleet", results, markdown(results))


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

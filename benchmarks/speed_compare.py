"""``coopnav bench speed``'s side-by-side part: coopnav against plain GTSAM, reading, inspect, output writing.

Each log is written once as a ROS1 bag (not timed); then, each in a fresh
child process (so neither side finds the other's caches warm, and the imports
are not timed): coopnav's smoothing and the plain GTSAM script
(:mod:`benchmarks.speed_plain`, :mod:`benchmarks.plain_gtsam`), ``coopnav
inspect`` on the bag (and ``inspect --screen``), and the output writing (:mod:`benchmarks.speed_outputs`).
The logs: the two-vehicle log of :mod:`benchmarks.speed_logs` (24 h, DR and
truth at 1 Hz, a range every 15 s), the fleet log of
:mod:`benchmarks.speed_fleet_logs` (6 h, 5 vehicles, ~590 000 messages) and,
for the writing, a 15-minute two-vehicle log at 10 Hz.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
import time
from pathlib import Path
from typing import Any

from benchmarks import plain_gtsam
from benchmarks.memory import run_child
from benchmarks.speed_fleet_logs import FleetSpec, fleet_messages
from benchmarks.speed_logs import LogSpec, generate
from benchmarks.speed_outputs import output_costs
from benchmarks.speed_plain import coopnav_fleet, coopnav_pair, held_fleet_config, plain_settings, same_job_s, write_bag
from coopnav.cli.inspect_run import run as inspect_run
from coopnav.estimators.graph import GraphConfig
from coopnav.io.tables import format_table

#: The two-vehicle pair (speed_logs' names) and the issue's targets.
PAIR = ("lv", "fv")
TARGET_RATIO = 1.5
TARGET_READ_MSG_S = 200_000.0
TARGET_INSPECT_MSG_S = 500_000.0
TARGET_WRITE_S = 1.0
#: The writing target's log: 15 minutes of two vehicles at 10 Hz.
OUTPUTS_SPEC = LogSpec(hours=0.25, dr_rate_hz=10.0)


def coopnav_child(bag: str, fleet: bool) -> None:
    """Child process entry: coopnav's side on one bag, printed as JSON."""
    out = coopnav_fleet(Path(bag)) if fleet else coopnav_pair(Path(bag), PAIR)[1]
    print(json.dumps(out))


def plain_child(bag: str, fleet: bool) -> None:
    """Child process entry: the plain GTSAM script on one bag, printed as JSON."""
    if fleet:
        cfg = held_fleet_config()
        settings = plain_settings(cfg, cfg.pair.fv, None)
    else:
        settings = plain_settings(GraphConfig(calibrate="off"), PAIR[1], PAIR)
    result = plain_gtsam.smooth(Path(bag), settings)
    print(json.dumps({**result.seconds, "messages": result.messages, "factors": result.graph.factors.size()}))


def inspect_child(bag: str, screen: bool = False) -> None:
    """Child process entry: ``coopnav inspect BAG [--screen]`` (its printout discarded), timed, printed as JSON."""
    started = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        inspect_run(argparse.Namespace(log=Path(bag), topics=None, suggest=None, screen=screen))
    print(json.dumps({"wall_s": time.perf_counter() - started}))


def outputs_child(bag: str) -> None:
    """Child process entry: :func:`~benchmarks.speed_outputs.output_costs`, printed as JSON."""
    print(json.dumps(output_costs(Path(bag), PAIR)))


def _sides(bag: Path, fleet: bool, messages: int) -> dict[str, Any]:
    ours = run_child(f"from benchmarks.speed_compare import *; coopnav_child({str(bag)!r}, {fleet!r})")
    plain = run_child(f"from benchmarks.speed_compare import *; plain_child({str(bag)!r}, {fleet!r})")
    inspect = run_child(f"from benchmarks.speed_compare import *; inspect_child({str(bag)!r})")
    screen = run_child(f"from benchmarks.speed_compare import *; inspect_child({str(bag)!r}, True)")
    return {"messages": messages, "coopnav": ours, "plain": plain, "ratio": same_job_s(ours) / plain["wall_s"],
            "ratio_with_scoring": ours["wall_s"] / plain["wall_s"],
            "read_msg_s": messages / ours["read_s"], "plain_read_msg_s": messages / plain["read_s"],
            "inspect_s": inspect["wall_s"], "inspect_msg_s": messages / inspect["wall_s"],
            "screen_s": screen["wall_s"], "screen_msg_s": messages / screen["wall_s"]}  # fmt: skip


def measure_compare(pair_hours: float, fleet_hours: float, outputs_spec: LogSpec = OUTPUTS_SPEC) -> dict[str, Any]:
    """Every side-by-side measurement (module docstring).

    Args:
        pair_hours: The two-vehicle log's length (the issue's: 24 h).
        fleet_hours: The 5-vehicle log's length (the issue's: 6 h).
        outputs_spec: The output-writing log.

    Returns:
        ``pair``, ``fleet`` (each side's seconds, the ratio, msg/s of reading and inspect)
        and ``outputs`` (:func:`~benchmarks.speed_outputs.output_costs`).
    """
    with tempfile.TemporaryDirectory(prefix="coopnav-speed-") as tmp:
        pair_bag, fleet_bag, out_bag = Path(tmp) / "pair.bag", Path(tmp) / "fleet.bag", Path(tmp) / "outputs.bag"
        n_pair = write_bag(generate(LogSpec(hours=pair_hours)).stream(truth=True), pair_bag)
        pair = _sides(pair_bag, False, n_pair)
        pair_bag.unlink()
        n_fleet = write_bag(fleet_messages(FleetSpec(hours=fleet_hours)), fleet_bag)
        fleet = _sides(fleet_bag, True, n_fleet)
        fleet_bag.unlink()
        write_bag(generate(outputs_spec).stream(truth=True), out_bag)
        outputs = run_child(f"from benchmarks.speed_compare import *; outputs_child({str(out_bag)!r})")
    pair |= {"hours": pair_hours, "vehicles": len(PAIR)}
    fleet |= {"hours": fleet_hours, "vehicles": FleetSpec().vehicles}
    outputs |= {"hours": outputs_spec.hours, "dr_rate_hz": outputs_spec.dr_rate_hz}
    return {"pair": pair, "fleet": fleet, "outputs": outputs}


def compare_targets(c: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The side-by-side targets: measured, target, met."""
    measured = {
        "ratio_pair": (c["pair"]["ratio"], TARGET_RATIO, "<="),
        "ratio_fleet": (c["fleet"]["ratio"], TARGET_RATIO, "<="),
        "read_msg_s": (min(c["pair"]["read_msg_s"], c["fleet"]["read_msg_s"]), TARGET_READ_MSG_S, ">="),
        "inspect_msg_s": (min(c["pair"]["inspect_msg_s"], c["fleet"]["inspect_msg_s"]), TARGET_INSPECT_MSG_S, ">="),
        "write_outputs_s": (c["outputs"]["write_outputs"]["compact"], TARGET_WRITE_S, "<="),
    }
    return {name: {"target": target, "measured": value, "met": value <= target if op == "<=" else value >= target}
            for name, (value, target, op) in measured.items()}  # fmt: skip


def compare_target_lines(r: dict[str, Any]) -> list[str]:
    """``speed.md``'s target lines of the side-by-side part."""
    t, c = r["targets"], r["side_by_side"]

    def met(name: str) -> str:
        return "met" if t[name]["met"] else "**not met**"

    p, f, out = c["pair"], c["fleet"], c["outputs"]
    return [
        f"- coopnav / plain GTSAM wall time, same graph, same run <= {TARGET_RATIO:g}: {p['ratio']:.2f} on the "
        f"{p['hours']:g} h two-vehicle log, {met('ratio_pair')}; {f['ratio']:.2f} on the {f['hours']:g} h "
        f"{f['vehicles']}-vehicle log ({f['messages']:,} messages), {met('ratio_fleet')}.",
        f"- Reading >= {TARGET_READ_MSG_S:,.0f} messages/s: {p['read_msg_s']:,.0f} (two vehicles), "
        f"{f['read_msg_s']:,.0f} (fleet), {met('read_msg_s')}.",
        f"- `inspect` >= {TARGET_INSPECT_MSG_S:,.0f} messages/s: {p['inspect_msg_s']:,.0f} (two vehicles), "
        f"{f['inspect_msg_s']:,.0f} (fleet), {met('inspect_msg_s')} (counts from the index; `inspect --screen`, "
        f"which decodes and screens every mapped message: {p['screen_msg_s']:,.0f} and {f['screen_msg_s']:,.0f}).",
        f"- Writing the outputs of a {out['hours'] * 60:g}-minute log <= {TARGET_WRITE_S:g} s (one estimator, "
        f"default `--bag compact`): {out['write_outputs']['compact']:.2f} s ({out['cpu_s']['compact']:.2f} s CPU), "
        f"{met('write_outputs_s')}.",
    ]


def _side_rows(c: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for name in ("pair", "fleet"):
        ours, plain = c[name]["coopnav"], c[name]["plain"]
        graph_plain = plain["wall_s"] - plain["read_s"]
        graph_ours = same_job_s(ours) - ours["read_s"]
        rows.append({"log": f"{c[name]['hours']:g} h, {c[name]['vehicles']} vehicles", "messages": c[name]["messages"],
                     "coopnav_s": same_job_s(ours), "plain_s": plain["wall_s"], "ratio": c[name]["ratio"],
                     "coopnav_read_s": ours["read_s"], "plain_read_s": plain["read_s"],
                     "coopnav_graph_s": graph_ours, "plain_graph_s": graph_plain,
                     "graph_ratio": graph_ours / graph_plain, "score_s": ours.get("score_s", 0.0),
                     "ratio_with_scoring": c[name]["ratio_with_scoring"]})  # fmt: skip
    return rows


def compare_markdown(c: dict[str, Any]) -> list[str]:
    """``speed.md``'s side-by-side section."""
    out = c["outputs"]
    rows = [{"output": k, "write_s": v} for k, v in out["per_output"].items()]
    whole = [{"--bag": k, "write_outputs_s": v, "cpu_s": out["cpu_s"][k]} for k, v in out["write_outputs"].items()]
    return [
        "## Side by side with plain GTSAM", "",
        "The same graph, built and solved by coopnav and by a hand-written GTSAM script "
        "(`benchmarks/plain_gtsam.py`: the bag read with rosbags into numpy arrays, the same factors, noise, "
        "priors, Cauchy kernel and stopping rule from DR initial values, `gtsam.Marginals` for the covariance "
        "at every range; `tests/benchmarks/test_speed_plain_gtsam.py` shows the two graphs have the same "
        "factors, initial error and optimum), each end to end on one bag in a fresh process, one after the "
        "other. coopnav: `coopnav smooth --estimator fg-batch --calibrate off` without its outputs (reading, "
        "the delayed start's global search, checkpoint solves, the covariance at every range, both tracks at "
        "every DR sample and their scores); the fleet: `coopnav smooth --fleet` (no covariance; every vehicle's "
        "track at each of its DR samples on both sides; coopnav's reading the truth and scoring against it, "
        "`score_s`, is timed apart and left out of `coopnav_s` and `ratio`, since the plain script has no truth "
        "to score: `ratio_with_scoring` keeps it in). The plain script reads only the DR and range topics (not "
        "the truth). Graph: everything after reading.", "",
        "```", format_table(_side_rows(c)).rstrip(), "```", "",
        f"## Writing the outputs ({out['hours'] * 60:g} minutes, two vehicles at {out['dr_rate_hz']:g} Hz, "
        f"{out['samples']} track samples, {out['estimates']} estimates)", "",
        "Each output alone (the helpers `write_outputs` calls), then `write_outputs` whole per `--bag`, staged "
        "and published as the command does; the log read first, as the command has it. `smooth.png` is "
        "matplotlib's fixed cost (drawing the ticks and text, PNG encoding), whatever the log's length.", "",
        "```", format_table(rows).rstrip(), "", format_table(whole).rstrip(), "```", "",
    ]  # fmt: skip

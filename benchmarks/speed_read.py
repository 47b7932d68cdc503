"""The speed bench's reading step alone: ``read_log`` of a bag, two source trees against each other.

``coopnav bench speed`` times reading inside its side-by-side children
(:func:`benchmarks.speed_plain.coopnav_pair`: ``read_s`` is :func:`coopnav.io.log.read_log`
of the bag, after the child's imports). This runs that step alone, in a fresh
interpreter per read (the caches as cold as the bench's), for two checkouts of
coopnav (``old`` and ``new``: their directories on ``PYTHONPATH``), alternating
which goes first in each round, so a shared machine's load falls on both alike.
Each round gives a ratio (old / new), of the wall time and of the CPU time; the
medians are reported, with the absolute messages per second. The CPU time is the
steadier figure on a loaded machine: the wall time there is mostly waiting for a core.

``python -m benchmarks.speed_read OLD_TREE NEW_TREE BAG... [--rounds N]``;
``--write DIR`` first writes the bench's two logs at ``--hours 6`` (the 6 h
two-vehicle log, the 1.5 h 5-vehicle log) as bags into ``DIR``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

#: The speed bench's side-by-side logs at ``--hours 6`` (its default 24 h and 6 h, scaled by 6 / 24).
PAIR_HOURS, FLEET_HOURS = 6.0, 1.5
#: What the bench's child has imported before it reads (GTSAM, the estimators, the pipeline).
BENCH_IMPORTS = "benchmarks.speed_compare"


#: The child: ``read_log`` of one bag after importing ``preload``, timed, printed as JSON. Inline code, not an
#: import of this module: the tree compared against may predate it.
_CHILD = """
import importlib, json, sys, time
importlib.import_module(sys.argv[2])
from coopnav.io.log import read_log
started, cpu = time.perf_counter(), time.process_time()
log = read_log(sys.argv[1])
wall_s, cpu_s = time.perf_counter() - started, time.process_time() - cpu
print(json.dumps({"wall_s": wall_s, "cpu_s": cpu_s, "messages": len(log.records)}))
"""


def _read(tree: Path, bag: Path, preload: str) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    command = [sys.executable, "-c", _CHILD, str(bag), preload]
    out = subprocess.run(command, env=env, cwd=tree, check=True, capture_output=True, text=True)
    got: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return got


def alternated(old: Path, new: Path, bag: Path, rounds: int, preload: str = BENCH_IMPORTS) -> dict[str, Any]:
    """Read one bag with both trees, ``rounds`` times each, alternating which reads first.

    Args:
        old: The checkout read first in even rounds.
        new: The other checkout.
        bag: The bag.
        rounds: Rounds (each one read by each tree).
        preload: The module each child imports before it reads (default: what the bench's child has).

    Returns:
        The medians of each tree's wall and CPU seconds, of the per-round ratios (old / new),
        and the messages per second they give.

    Raises:
        ValueError: If ``rounds`` is below 1, or the two trees read different record counts.
    """
    if rounds < 1:
        raise ValueError(f"rounds={rounds}: give at least 1")
    runs: list[dict[str, dict[str, Any]]] = []
    for k in range(rounds):
        order = (("old", old), ("new", new)) if k % 2 == 0 else (("new", new), ("old", old))
        runs.append({name: _read(tree, bag, preload) for name, tree in order})
    counts = {r[side]["messages"] for r in runs for side in ("old", "new")}
    if len(counts) != 1:
        raise ValueError(f"{bag}: the trees read different record counts {sorted(counts)}; compare the same reader")
    n = counts.pop()

    def median(side: str, key: str) -> float:
        return float(statistics.median(r[side][key] for r in runs))

    return {
        "bag": str(bag), "messages": n, "rounds": rounds,
        "old_wall_s": median("old", "wall_s"), "new_wall_s": median("new", "wall_s"),
        "old_cpu_s": median("old", "cpu_s"), "new_cpu_s": median("new", "cpu_s"),
        "ratio_wall": statistics.median(r["old"]["wall_s"] / r["new"]["wall_s"] for r in runs),
        "ratio_cpu": statistics.median(r["old"]["cpu_s"] / r["new"]["cpu_s"] for r in runs),
        "old_msg_s": n / median("old", "wall_s"), "new_msg_s": n / median("new", "wall_s"),
        "new_msg_s_cpu": n / median("new", "cpu_s"),
    }  # fmt: skip


def write_logs(out_dir: Path) -> list[Path]:
    """The speed bench's two side-by-side logs at ``--hours 6``, written as bags (``pair.bag``, ``fleet.bag``)."""
    from benchmarks.speed_fleet_logs import FleetSpec, fleet_messages  # noqa: PLC0415
    from benchmarks.speed_logs import LogSpec, generate  # noqa: PLC0415
    from benchmarks.speed_plain import write_bag  # noqa: PLC0415

    out_dir.mkdir(parents=True, exist_ok=True)
    pair, fleet = out_dir / "pair.bag", out_dir / "fleet.bag"
    write_bag(generate(LogSpec(hours=PAIR_HOURS)).stream(truth=True), pair)
    write_bag(fleet_messages(FleetSpec(hours=FLEET_HOURS)), fleet)
    return [pair, fleet]


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.speed_read`` (module docstring); prints one JSON line per bag."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed_read", description=__doc__.split("\n")[0])
    parser.add_argument("old", type=Path, help="the checkout to compare against (its root directory)")
    parser.add_argument("new", type=Path, help="the checkout measured")
    parser.add_argument("bags", type=Path, nargs="*", help="bags to read")
    parser.add_argument("--rounds", type=int, default=6, help="reads per tree and bag (default 6)")
    parser.add_argument("--write", type=Path, help="first write the bench's two logs as bags into this directory")
    args = parser.parse_args(argv)
    bags = [*args.bags, *(write_logs(args.write) if args.write else [])]
    if not bags:
        parser.error("give bags to read, or --write DIR")
    for bag in bags:
        print(json.dumps(alternated(args.old.resolve(), args.new.resolve(), bag.resolve(), args.rounds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

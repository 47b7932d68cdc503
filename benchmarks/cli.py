"""``coopnav bench NAME``: run a benchmark and write its numbers to ``benchmarks/results/``.

Every runner in :data:`BENCHMARKS` has one signature, :data:`Runner`::

    def run(out_dir: Path, options: BenchOptions | None = None) -> int

It writes its results into ``out_dir`` and returns an exit code (0: done and
every goal met). ``options`` (:class:`benchmarks.options.BenchOptions`) carries
what the command line says beyond the directory: ``options.parallel`` is where
independent runs go (``--executor serial|process|ray``, ``--workers N``,
``--ray-address``); a benchmark that runs seeds, swept values or missions maps
them with ``options.parallel.map(fn, items)`` (``fn`` at module level, each item
carrying its own seed), one that has nothing to spread ignores it. ``None``
means the defaults (a local process pool), so a runner can be called from
Python as ``run(out_dir)``. A new benchmark is a module with that ``run`` and
one entry in :data:`BENCHMARKS`.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.options import BenchOptions
from coopnav import parallel
from coopnav.errors import ConfigError

#: ``run(out_dir, options)`` returning an exit code (see the module docstring).
Runner = Callable[[Path, BenchOptions], int]

#: Benchmark name -> the module whose ``run`` is its runner, in the order ``coopnav bench`` runs them.
#: Modules, not functions: a benchmark's code is imported only when it runs.
BENCHMARKS: dict[str, str] = {
    "thesis-study": "benchmarks.thesis_study",
    "sim": "benchmarks.sim_bench",
    "estimators": "benchmarks.estimators_bench",
    "kernels": "benchmarks.kernels_bench",
    "plaza": "benchmarks.plaza_bench",
    "fleet": "benchmarks.fleet_bench",
    "speed": "benchmarks.speed_bench",
    "ftl": "benchmarks.ftl_bench",
    "foreign": "benchmarks.foreign_bench",
    "ekf-noise": "benchmarks.ekf_noise_bench",
    "calibration": "benchmarks.calibration_bench",
    "robustness": "benchmarks.robustness_bench",
}


def load_runner(name: str) -> Runner:
    """Import a benchmark and return its runner.

    Args:
        name: A key of :data:`BENCHMARKS`.

    Returns:
        Its module's ``run``.
    """
    runner: Runner = importlib.import_module(BENCHMARKS[name]).run
    return runner


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``bench`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    p = subparsers.add_parser("bench", help="run benchmarks, write benchmarks/results/")
    p.add_argument("names", nargs="*", metavar="NAME", help=f"any of {list(BENCHMARKS)} (default: all)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"), help="results directory")
    p.add_argument("--hours", type=float, metavar="H",
                   help="scale a long-log benchmark's missions to this length (speed: the 24 h log; default: "
                        "its own lengths)")  # fmt: skip
    p.add_argument("--missions", type=int, metavar="N",
                   help="ftl: also fly a Monte Carlo of N randomised 2 h drift missions (default: none)")  # fmt: skip
    p.add_argument("--groups", metavar="G,G",
                   help="robustness: only these case groups, comma-separated (default: all)")  # fmt: skip
    p.add_argument("--stride", type=int, metavar="N",
                   help="robustness: every N-th case of each group, the same every run (default: all)")  # fmt: skip
    parallel.add_arguments(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the named benchmarks (all when none is named).

    Args:
        args: Parsed arguments.

    Returns:
        The first non-zero exit code once all have run, or 0.
    """
    names = args.names or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise ConfigError(f"unknown benchmark {unknown[0]!r}; choose from {list(BENCHMARKS)}")
    groups = None if args.groups is None else tuple(g.strip() for g in args.groups.split(",") if g.strip())
    options = BenchOptions(parallel=parallel.from_args(args), hours=args.hours, missions=args.missions,
                           groups=groups, stride=args.stride)  # fmt: skip
    # Every benchmark runs: one that misses a goal must not leave the others' results stale.
    codes = [load_runner(name)(args.out, options) for name in names]
    return next((c for c in codes if c), 0)

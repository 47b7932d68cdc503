"""``coopnav bench NAME``: run a benchmark and write its numbers to ``benchmarks/results/``."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks import estimators_bench, ftl_bench, kernels_bench, plaza_bench, sim_bench, thesis_study
from coopnav.errors import ConfigError

#: Benchmark name -> runner(out_dir) returning an exit code.
BENCHMARKS: dict[str, Callable[[Path], int]] = {
    "thesis-study": thesis_study.run,
    "sim": sim_bench.run,
    "estimators": estimators_bench.run,
    "kernels": kernels_bench.run,
    "plaza": plaza_bench.run,
    "ftl": ftl_bench.run,
}


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``bench`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    p = subparsers.add_parser("bench", help="run benchmarks, write benchmarks/results/")
    p.add_argument("names", nargs="*", metavar="NAME", help=f"any of {list(BENCHMARKS)} (default: all)")
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"), help="results directory")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run the named benchmarks (all when none is named).

    Args:
        args: Parsed arguments.

    Returns:
        The first non-zero exit code, or 0.
    """
    names = args.names or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise ConfigError(f"unknown benchmark {unknown[0]!r}; choose from {list(BENCHMARKS)}")
    for name in names:
        code = BENCHMARKS[name](args.out)
        if code:
            return code
    return 0

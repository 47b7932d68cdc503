"""``coopnav sim SCENARIO.toml --out DIR``: run a scenario, write its mission log and reports.

The log is a ROS1 bag by default (``--format bag``): one file, like the JSONL
log it replaces, that carries its own message definitions, metadata and topic
map, so any ROS tool (rosbag, rqt_bag, Foxglove, rosbags) opens it without
coopnav's packages and ``rosbags-convert`` turns it into a ROS2 bag. ``db3``
and ``mcap`` write a ROS2 bag directory ``DIR/mission/`` instead, and
``jsonl`` the plain-text mission log. The outputs appear in ``--out`` all at
once; an existing non-empty ``--out`` is refused unless ``--overwrite``, which
replaces it whole.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any, Literal, get_args

from coopnav import limits, validate
from coopnav.cli.flags import positive_amount
from coopnav.errors import ConfigError
from sim import paths

LogFormat = Literal["bag", "db3", "mcap", "jsonl"]
LOG_FORMATS: tuple[LogFormat, ...] = get_args(LogFormat)
DEFAULT_FORMAT: LogFormat = "bag"


def _scenario_path(text: str) -> Path:
    p = Path(text)
    # os.path's tests answer False on any error (a name too long, a NUL byte) instead of raising inside
    # argparse; whatever is wrong with the path is then reported by the loader's input checks.
    if os.path.lexists(p):
        return p
    for bundled in (paths.SCENARIOS_DIR / text, paths.SCENARIOS_DIR / f"{text}.toml"):
        if os.path.isfile(bundled):
            return bundled  # a bundled scenario by name
    return p


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``sim`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    bundled = ", ".join(sorted(p.stem for p in paths.SCENARIOS_DIR.glob("*.toml")))
    p = subparsers.add_parser(
        "sim",
        help="simulate a scenario: vehicles, DR error, acoustic channel; write a mission log",
        description=f"Run a scenario file (or a bundled one by name: {bundled}).",
    )
    p.add_argument("scenario", type=_scenario_path, metavar="SCENARIO.toml")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (log, reports, summary)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing non-empty --out (whole)")

    def seed(text: str) -> int:
        try:
            return validate.int_at_least("--seed", int(text), 0)
        except (ValueError, ConfigError) as exc:
            raise argparse.ArgumentTypeError(f"--seed={text!r} must be an integer >= 0") from exc

    duration = positive_amount("--duration", "s", "seconds", limits.DURATION_S)

    p.add_argument(
        "--format", dest="log_format", choices=LOG_FORMATS, default=DEFAULT_FORMAT,
        help=f"mission log format (default {DEFAULT_FORMAT}: a ROS1 bag; db3/mcap: a ROS2 bag directory)",
    )  # fmt: skip
    p.add_argument("--seed", type=seed, default=None, help="override the scenario's seed")
    p.add_argument("--duration", type=duration, default=None, metavar="S", help="override the duration (s)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav sim``.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    # The simulator and the bag writer: imported only when the command runs, not for --help.
    from sim.cli_run import run as run_sim  # noqa: PLC0415

    return run_sim(args)

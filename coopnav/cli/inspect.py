"""``coopnav inspect LOG [--topics MAP.toml]``: what a log holds and what coopnav can use of it.

For a bag: every topic with its type, message count and time span, the role
coopnav gives it (from ``--topics``, the map a coopnav bag embeds, or a guess),
then either how many messages the map's topics hold (from the bag's index;
``--screen`` decodes them all and reports what reading with that map repairs
and rejects), or a suggested topic map to save, check and pass with
``--topics`` (``--suggest MAP.toml`` writes it to a new file). For a JSONL mission log:
the records by type (a ``--topics`` map is read, so a bad one is reported, and
then refused: such a log carries its own record types).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``inspect`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    p = subparsers.add_parser(
        "inspect",
        help="list a log's topics, which coopnav can use, and suggest a topic map",
        description=__doc__.splitlines()[0] if __doc__ else None,
    )
    p.add_argument("log", type=Path, metavar="LOG", help="a .bag, .db3, .mcap, ROS2 bag directory or .jsonl log")
    p.add_argument(
        "--topics",
        type=Path,
        metavar="MAP.toml",
        help="topic map to check the bag against (bags only: a .jsonl log names its record types itself)",
    )
    p.add_argument(
        "--suggest",
        type=Path,
        metavar="MAP.toml",
        help="write the topic map guessed from the bag's topics to this new file (check it, then pass --topics)",
    )
    p.add_argument(
        "--screen",
        action="store_true",
        help="decode every message of the mapped topics and report what reading will sort, repair or reject "
        "(default: counts from the bag's index only)",
    )
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav inspect``.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    # The bag readers load rosbags: imported only when the command runs, not for --help.
    from coopnav.cli.inspect_run import run as run_inspect  # noqa: PLC0415

    return run_inspect(args)

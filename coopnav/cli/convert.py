"""``coopnav convert IN OUT``: convert between bags, JSONL mission logs, PyFG factor graphs and TUM trajectories.

The format of each side comes from its name: ``.bag``, ``.db3`` or ``.mcap``
(a ROS bag; a ROS2 bag directory as input), ``.jsonl`` (coopnav's mission log),
``.pyfg`` (PyFactorGraph's planar text format) and ``.tum`` (one vehicle's TUM
trajectory; ``--vehicle`` names it) or a directory of ``<vehicle>.tum`` files
(any OUT without a suffix). A TUM trajectory is written in ENU for evo
(``evo_ape tum truth.tum estimate.tum``) and read as truth. PyFG needs each
odometry edge's covariance, which coopnav's DR does not carry: writing one
takes ``--odom-sigma`` and ``--heading-sigma``. The beacons the log holds
(a bag's topic map or embedded map, a JSONL header, a PyFG file's landmark
priors) become landmark priors with their survey sigma; ``--beacon`` gives a
beacon the log does not hold, or moves one it does (said on stderr). What one
format cannot hold is listed on stderr.

IN may also name a dataset coopnav loads itself (``plaza1``, ``plaza2``: the
CMU Plaza sets in the gtsam wheel), so it can be smoothed like a user's log:
``coopnav convert plaza1 plaza1.pyfg`` writes its PyFG graph (odometry
covariances from Plaza's tuned noise, the beacons as landmark priors), and
``coopnav convert plaza1 plaza1.mcap`` a bag and its topic map with the
beacons beside it (``plaza1.toml``); such an export never overwrites.

An existing OUT is refused unless ``--overwrite``; the input is only read.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``convert`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    p = subparsers.add_parser("convert", help="convert between bag, JSONL, PyFG and TUM",
                              description=__doc__.splitlines()[0] if __doc__ else None)  # fmt: skip
    p.add_argument(
        "input",
        type=Path,
        metavar="IN",
        help="a bag, .jsonl log, .pyfg graph, .tum file or TUM directory, or a dataset (plaza1, plaza2)",
    )
    p.add_argument("output", type=Path, metavar="OUT", help="a .bag/.db3/.mcap, .jsonl, .pyfg, .tum or a directory")
    p.add_argument("--topics", type=Path, metavar="MAP.toml", help="topic map for a bag coopnav did not write")
    p.add_argument("--vehicle", help="the vehicle of a single .tum file (default: its file name)")
    p.add_argument("--track", choices=("dr", "truth"),
                   help="TUM output: the DR (or smoothed) track, or the truth (default dr)")  # fmt: skip
    p.add_argument("--odom-sigma", type=float, metavar="M", help="PyFG output: one-sigma error of a DR step (m)")
    p.add_argument("--heading-sigma", type=float, metavar="RAD",
                   help="PyFG output: one-sigma error of a DR step's heading change (rad)")  # fmt: skip
    p.add_argument("--beacon", action="append", default=[], metavar="NAME=NORTH,EAST",
                   help="PyFG output: a beacon's known position, beyond the log's own (m; repeatable)")  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Convert IN to OUT.

    Args:
        args: Parsed arguments.

    Returns:
        0.
    """
    # The readers and writers: imported only when the command runs, not for --help.
    from coopnav.cli.convert_run import run as run_convert  # noqa: PLC0415

    return run_convert(args)

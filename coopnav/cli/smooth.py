"""``coopnav smooth LOG``: offline smoothing of a whole mission log with one or every estimator.

Writes the directory ``--out`` (default ``smooth-<log name>`` in the working
directory) all at once when everything has been computed; an existing
non-empty one is refused unless ``--overwrite`` (which replaces it whole), and
so is one inside the log (a ROS2 bag directory) or holding it:

* ``<estimator>/corrections.csv``: the correction at every range used, its
  covariance, its status (ok, prior, ambiguous, inconsistent) and, with
  ground truth, the true correction and the error;
* ``<estimator>/trajectories.csv``: the LV's track in the FV's DR frame
  (``LV DR + c``, with the correction's covariance) and the FV's DR at every FV
  DR sample of the log: after the last range the LV's track is propagated with
  DR and its covariance grows with the drift prior;
* ``<estimator>/smoothed.bag`` (``--bag``): a ROS1 bag of both tracks (vehicles
  ``<lv>`` and ``<fv>``); ``compact`` (the default) at ``--bag-rate`` (1 Hz),
  ``full`` at every DR sample with the estimates, ``none`` writes none;
* ``smooth.json``: per estimator the counts, wall time and, with truth, the
  error's RMSE, median, maximum and final value, plus what reading the log
  repaired or rejected, the calibrated noise models with their standard
  errors, each estimator's resolved config, the inputs' SHA-256, the stamp
  ``t = 0`` is, the gauge (the FV's DR frame) and what the scores used;
  ``smooth.png``: errors over time (seconds from the log's start) and the tracks.

* ``<estimator>/calibrated.toml`` (a calibrated batch graph): its calibrated
  config for ``fg-batch``, ``fg-isam2`` and ``fg-fixed-lag``, to reuse with
  ``--config`` on another log of the same vehicles (``--config`` takes the run's
  ``smooth.json`` as well, for the same config).

CSV rows have the log's own stamp ``t`` and ``t_rel_s``, seconds from the log's
start (its first record), which ``smooth.json`` states (``time``).

With ``--calibrate auto`` (the graphs' default) the batch graph estimates its
noise models (odometry per vehicle, odometry scale per vehicle, range sigma per
link) from the log's own residuals before smoothing; ``off`` uses the config's.

The log is only read. Which vehicle leads is found from the log (the sender of
the status reports, or the simulator's scenario) unless ``--lv``/``--fv`` say.

A log with no pair to compare (more than two vehicles, or one vehicle and fixed
beacons: a topic map's ``[beacons.NAME]``, a PyFG file's landmark priors), or
``--fleet``, is smoothed as a fleet instead (:mod:`coopnav.cli.smooth_fleet`):
``fleet.json`` and every vehicle's track.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Literal, get_args

from coopnav import limits
from coopnav.cli.flags import positive_amount
from coopnav.estimators import registry

BagMode = Literal["none", "compact", "full"]
BAG_MODES: tuple[BagMode, ...] = get_args(BagMode)
#: A bag beside every run, small enough to keep (``full`` is ~1.8 MB a 20-minute estimator, ``compact`` ~20x less).
DEFAULT_BAG: BagMode = "compact"
#: The compact bag's rate: a sample a second draws a track at AUV speeds (~1-2 m/s) to a metre or two.
DEFAULT_BAG_RATE_HZ = 1.0
_bag_rate = positive_amount("--bag-rate", "Hz", "Hz", limits.OUTPUT_RATE_HZ)


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``smooth`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    p = subparsers.add_parser("smooth", help="smooth a whole mission log offline, score it against truth",
                              description=__doc__.splitlines()[0] if __doc__ else None)  # fmt: skip
    p.add_argument("log", type=Path, metavar="LOG",
                   help="a .bag, .db3, .mcap, ROS2 bag directory, .jsonl log or .pyfg factor graph")  # fmt: skip
    p.add_argument("--estimator", action="append", choices=[*registry.names(), "all"], metavar="NAME",
                   help=f"one of {', '.join(registry.names())} or 'all' (repeatable; default fg-batch)")  # fmt: skip
    p.add_argument("--config", type=Path, metavar="FILE.toml",
                   help="estimator settings: [estimator.NAME] tables of each estimator's config (or a "
                        "calibrated run's smooth.json); without --estimator, the estimators it names run (the "
                        "fleet view: one fg-batch, fg-isam2 or fg-fixed-lag table)")  # fmt: skip
    p.add_argument("--topics", type=Path, metavar="MAP.toml", help="topic map for a bag coopnav did not write")
    p.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: smooth-<log name>)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing non-empty --out (whole)")
    p.add_argument("--calibrate", choices=("auto", "off"),
                   help="fg-batch (and the fleet view's batch): calibrate the noise models on the log "
                        "(default: the config's, auto)")  # fmt: skip
    p.add_argument("--lv", help="the leader's vehicle name (default: found from the log)")
    p.add_argument("--fv", help="the follower's vehicle name (default: found from the log)")
    p.add_argument("--fleet", action="store_true",
                   help="smooth every vehicle together and write each one's track (the default for a log of "
                        "more than two vehicles and no --lv/--fv)")  # fmt: skip
    p.add_argument("--bag", choices=BAG_MODES,
                   help=f"smoothed.bag: compact (the tracks at --bag-rate), full (every DR sample and the "
                        f"estimates) or none (default {DEFAULT_BAG})")  # fmt: skip
    p.add_argument("--bag-rate", type=_bag_rate, metavar="HZ",
                   help=f"the compact bag's rate (default {DEFAULT_BAG_RATE_HZ:g} Hz)")  # fmt: skip
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Smooth the log with each chosen estimator, write the outputs, print the comparison.

    Args:
        args: Parsed arguments.

    Returns:
        0.
    """
    # The readers, the pipeline and matplotlib: imported only when the command runs, not for --help.
    from coopnav.cli.smooth_run import run as run_smooth  # noqa: PLC0415

    return run_smooth(args)

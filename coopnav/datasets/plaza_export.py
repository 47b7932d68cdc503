"""The CMU Plaza data as files a user smooths with the CLI: a PyFG graph, or a bag and its topic map.

:func:`export_plaza` writes what :func:`~coopnav.datasets.load_plaza` gives
(the robot's DR and truth, its ranges to the four beacons, the beacons'
surveyed positions) in either form, chosen by the output's suffix:

- ``.pyfg``: the robot's pose chain (``VERTEX_SE2`` holding the truth, one pose
  per DR sample), each ``EDGE_SE2`` with the covariance coopnav's odometry
  model gives that step (:class:`ModelEdgeNoise`), the start prior, the beacons
  as ``VERTEX_XY`` landmarks held by a ``VERTEX_XY:PRIOR`` of their survey
  sigma, and every range as ``EDGE_RANGE`` with its variance. ``coopnav smooth
  plaza1.pyfg`` reads the priors back as fixed beacons.
- ``.bag``, ``.db3`` or ``.mcap``: coopnav's bag of the same records
  (:class:`~coopnav.io.bags.BagWriter`) and beside it, by default
  ``<name>.toml``, its topic map with the beacons' ``[beacons.NAME]`` tables:
  ``coopnav smooth plaza1.bag --topics plaza1.toml``.

Nothing is overwritten: an existing output is refused before anything is
written, and each file appears whole or not at all.
"""

from __future__ import annotations

import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import get_args

from coopnav.datasets.plaza import PlazaData, PlazaName
from coopnav.errors import ConfigError, OutputError
from coopnav.estimators.graph.factors import odometry_sigmas
from coopnav.estimators.parts import OdometryNoise
from coopnav.io.atomic import atomic_write_text, path_problem
from coopnav.io.bags import BagWriter
from coopnav.io.bags.bagfile import SUFFIXES, ros2_directory
from coopnav.io.bags.beacons import DEFAULT_SURVEY_SIGMA_M, Beacon
from coopnav.io.formats.pyfg import PYFG_SUFFIX, format_pyfg
from coopnav.io.formats.pyfg_graph import Cov6, PyfgGraph
from coopnav.io.formats.pyfg_records import records_to_graph
from coopnav.io.formats.pyfg_steps import Pose, diagonal_covariance
from coopnav.models.drift import DriftPrior

#: Plaza's wheel odometry on paving, as ``coopnav bench plaza`` tunes it (``plaza.md``): 2 % of
#: the distance along track, 1 % across, and a heading walk of 60 deg/sqrt(h) (Plaza2's gyro
#: drifts about 0.3 deg/s, which a tighter walk fights).
PLAZA_ODOMETRY = OdometryNoise(along_sigma_frac=0.02, cross_sigma_frac=0.01, heading_walk_deg_per_sqrt_h=60.0)
#: The start pose is GT's first row (surveyed): 0.5 m and 5 deg leave room for its own error.
PLAZA_PRIOR = DriftPrior(compass_bias_sigma_deg=5.0, origin_sigma_m=0.5)
#: The datasets there are to export (``coopnav convert plaza1 OUT``).
DATASETS: tuple[str, ...] = get_args(PlazaName)
#: The generator named in an exported bag's metadata.
GENERATOR = "coopnav dataset export"


@dataclass(frozen=True, slots=True)
class ModelEdgeNoise:
    """PyFG covariances from coopnav's odometry model (:class:`~coopnav.io.formats.pyfg_steps.EdgeNoise`).

    A step's along- and across-track sigmas grow with its length and its heading's
    with the square root of its duration, exactly as the factor graph's odometry
    factors (:func:`~coopnav.estimators.graph.factors.odometry_sigmas`); the start prior
    is the drift prior's origin sigmas.

    Attributes:
        odometry: The DR noise.
        prior: The start pose's prior.
    """

    odometry: OdometryNoise = field(default_factory=lambda: PLAZA_ODOMETRY)
    prior: DriftPrior = field(default_factory=lambda: PLAZA_PRIOR)

    def start_covariance(self) -> Cov6:
        """The drift prior's origin sigmas (m, m, rad) as a diagonal covariance."""
        return diagonal_covariance(*self.prior.origin_sigmas())

    def step_covariance(self, step: Pose, dt_s: float) -> Cov6:
        """The odometry factor's sigmas for a step of this length and duration, as a diagonal covariance."""
        along, across, heading = odometry_sigmas(self.odometry, math.hypot(step[0], step[1]), dt_s).tolist()
        return diagonal_covariance(along, across, heading)


def plaza_beacons(data: PlazaData, sigma_m: float = DEFAULT_SURVEY_SIGMA_M) -> tuple[Beacon, ...]:
    """The dataset's beacons at their surveyed positions, each with one survey sigma.

    Args:
        data: The dataset.
        sigma_m: The survey's one-sigma (m; the data gives none: default exact, 1 mm).

    Returns:
        The beacons, by name.
    """
    return tuple(Beacon(name, north, east, None, sigma_m) for name, (north, east) in sorted(data.beacons.items()))


def plaza_graph(
    data: PlazaData, noise: ModelEdgeNoise | None = None, beacon_sigma_m: float = DEFAULT_SURVEY_SIGMA_M
) -> tuple[PyfgGraph, list[str]]:
    """The dataset as a PyFG graph (see the module docstring).

    Args:
        data: The dataset.
        noise: The edges' and start prior's covariances (default Plaza's tuning).
        beacon_sigma_m: The beacons' prior sigma (m).

    Returns:
        The graph, and the notes of :func:`~coopnav.io.formats.pyfg_records.records_to_graph`.
    """
    beacons = plaza_beacons(data, beacon_sigma_m)
    return records_to_graph(
        data.messages, noise or ModelEdgeNoise(), {b.name: (b.north, b.east) for b in beacons},
        {b.name: b.sigma_m for b in beacons},
    )  # fmt: skip


def _refuse_existing(path: Path) -> None:
    problem = path_problem(path)
    if problem is not None:
        raise OutputError(f"{path}: {problem}")
    if path.exists():
        raise OutputError(f"{path} exists; choose a new name or remove it (an export never overwrites)")


def export_plaza(
    data: PlazaData, out: str | Path, topic_map: str | Path | None = None, *,
    beacon_sigma_m: float = DEFAULT_SURVEY_SIGMA_M,
) -> list[Path]:  # fmt: skip
    """Write the dataset as a PyFG file, or as a bag and its topic map (by ``out``'s suffix).

    Args:
        data: The dataset.
        out: A ``.pyfg`` file, or a ``.bag``, ``.db3`` or ``.mcap`` bag.
        topic_map: A bag's topic map (default: ``out`` with the suffix ``.toml``); a PyFG
            file needs none.
        beacon_sigma_m: The beacons' survey one-sigma (m).

    Returns:
        The paths written (the bag as the path it is read by: a ROS2 bag's directory).

    Raises:
        ConfigError: For a suffix that is neither, or a topic map given with PyFG.
        OutputError: If an output exists or cannot be written; nothing is left then.
    """
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix == PYFG_SUFFIX:
        if topic_map is not None:
            raise ConfigError(f"{path}: a PyFG file holds its beacons itself; drop the topic map")
        _refuse_existing(path)
        graph, _ = plaza_graph(data, beacon_sigma_m=beacon_sigma_m)
        return [atomic_write_text(path, format_pyfg(graph))]
    if suffix not in SUFFIXES:
        what = suffix or "a name without a suffix"
        raise ConfigError(f"{path}: cannot export to {what}; give a .pyfg, .bag, .db3 or .mcap name")
    map_path = Path(topic_map) if topic_map is not None else path.with_suffix(".toml")
    bag_path = path if SUFFIXES[suffix] == "ros1" else ros2_directory(path)
    for target in (bag_path, map_path):
        _refuse_existing(target)
    beacons = plaza_beacons(data, beacon_sigma_m)
    meta = {"generator": GENERATOR, "dataset": data.name, "quirks": list(data.quirks.notes)}
    with BagWriter(path, meta, beacons) as bag:  # the bag embeds the beacons; the map shows them to edit
        for record in data.messages:
            bag.write(record)
        tmap = bag.topic_map()
    try:
        atomic_write_text(map_path, tmap.to_toml())
    except BaseException:
        # A bag without its map is half an export: take it back.
        shutil.rmtree(bag_path) if bag_path.is_dir() else bag_path.unlink()
        raise
    return [bag_path, map_path]

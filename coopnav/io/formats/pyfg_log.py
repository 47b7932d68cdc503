"""A PyFG file read as a mission log, so ``coopnav smooth`` takes it like a bag or a JSONL log.

The records are :func:`~coopnav.io.formats.pyfg_records.graph_to_records`'s:
each robot's vertices as truth, its odometry chain as DR, the ranges. A
landmark with a prior (``VERTEX_XY:PRIOR``) is a fixed beacon at the prior's
position, with its sigma (:func:`landmark_fixes`); it travels with the log as a
topic map of beacons only (:attr:`~coopnav.io.log.MissionLog.topic_map`), as a
bag's surveyed beacons do. A landmark without a prior is an unknown of the
SLAM problem, which coopnav does not estimate: ranges to it are left unused
(the fleet view says how many). What had no record is in the read report's notes.
"""

from __future__ import annotations

import math
from pathlib import Path

from coopnav.errors import ConfigError, LogFormatError
from coopnav.io.bags.beacons import Beacon
from coopnav.io.bags.topicmap import TopicMap
from coopnav.io.formats.pyfg import PYFG_SUFFIX, read_pyfg
from coopnav.io.formats.pyfg_graph import PyfgGraph
from coopnav.io.formats.pyfg_records import graph_to_records
from coopnav.io.log import MissionLog
from coopnav.io.report import ReadReport
from coopnav.io.screen import record_time
from coopnav.messages import Point2

__all__ = ["PYFG_SUFFIX", "landmark_fixes", "read_pyfg_log"]


def landmark_fixes(graph: PyfgGraph) -> tuple[dict[str, Point2], dict[str, float], list[str]]:
    """The landmarks a graph holds by a prior (``VERTEX_XY:PRIOR``), as fixed beacons.

    coopnav holds a beacon by one sigma on both axes, so an anisotropic prior is
    held at its largest axis's sigma (the looser one; said in the notes).

    Args:
        graph: The graph.

    Returns:
        Landmark name -> ``(x, y)`` (north, east), name -> one-sigma (m), and notes.

    Raises:
        LogFormatError: For a landmark given two priors, or a covariance that is not
            positive definite.
    """
    where: dict[str, Point2] = {}
    sigmas: dict[str, float] = {}
    notes: list[str] = []
    for p in graph.landmark_priors:
        if p.name in where:
            raise LogFormatError(f"two VERTEX_XY:PRIOR on {p.name}: its position is given twice; keep one")
        cxx, cxy, cyy = p.covariance
        # The 2x2 covariance's eigenvalues: mid +- half.
        mid, half = (cxx + cyy) / 2.0, math.hypot((cxx - cyy) / 2.0, cxy)
        if not mid - half > 0.0:
            raise LogFormatError(
                f"VERTEX_XY:PRIOR {p.name}: covariance ({cxx!r}, {cxy!r}, {cyy!r}) is not positive definite; "
                "give c_xx c_xy c_yy of a real covariance"
            )
        where[p.name], sigmas[p.name] = (p.x, p.y), math.sqrt(mid + half)
        if half > 0.0:
            notes.append(f"{p.name}'s prior is not isotropic; held at its largest sigma, {sigmas[p.name]:g} m")
    return where, sigmas, notes


def read_pyfg_log(path: str | Path) -> MissionLog:
    """Read a planar PyFG file (through the input door) as a mission log.

    Args:
        path: The ``.pyfg`` file.

    Returns:
        The log: records in time order, the landmark priors as the topic map's
        beacons, the notes in its report.

    Raises:
        LogFormatError: If the file cannot be read, a line is bad, a chain is broken,
            or a landmark prior is unusable.
    """
    p = Path(path)
    graph = read_pyfg(p)
    records, notes = graph_to_records(graph, fixed_landmarks=True)
    where, sigmas, more = landmark_fixes(graph)
    beacons = []
    for name, (north, east) in where.items():
        try:
            beacons.append(Beacon(name, north, east, None, sigmas[name]))
        except ConfigError as exc:
            raise LogFormatError(f"{p}: VERTEX_XY:PRIOR {name}: {exc}") from None
        notes.append(f"landmark {name} is a fixed beacon at north {north:g}, east {east:g} (sigma {sigmas[name]:g} m)")
    records.sort(key=record_time)  # stable: truth, then DR, then ranges at one time, as built
    report = ReadReport(notes=tuple(notes + more))
    return MissionLog(p, {"format": "pyfg"}, tuple(records), TopicMap(beacons=tuple(beacons)), report, tuple(beacons))

"""A PyFG file as a mission log: landmark priors written and read back as fixed beacons, refusals one line."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from coopnav.errors import LogFormatError
from coopnav.io.bags import TopicMap
from coopnav.io.bags.bagfile import BagError
from coopnav.io.formats.pyfg import format_pyfg, parse_pyfg
from coopnav.io.formats.pyfg_log import landmark_fixes
from coopnav.io.formats.pyfg_records import records_to_graph
from coopnav.io.formats.pyfg_steps import OdometryNoise
from coopnav.io.log import check_log, read_log
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

# Robot A drives 2 m north; L0 is held by an isotropic prior, L1 by an anisotropic one, L2 by none.
TEXT = """\
VERTEX_SE2 0.0 A0 0.0 0.0 0.0
VERTEX_SE2 1.0 A1 1.0 0.0 0.0
VERTEX_SE2 2.0 A2 2.0 0.0 0.0
VERTEX_XY L0 10.0 -4.0
VERTEX_XY L1 -3.0 8.0
VERTEX_XY L2 5.0 5.0
VERTEX_SE2:PRIOR 0.0 A0 0.0 0.0 0.0 0.01 0.0 0.0 0.01 0.0 0.001
VERTEX_XY:PRIOR 0.0 L0 10.0 -4.0 0.25 0.0 0.25
VERTEX_XY:PRIOR 0.0 L1 -3.0 8.0 0.09 0.0 0.16
EDGE_SE2 1.0 A0 A1 1.0 0.0 0.0 0.01 0.0 0.0 0.01 0.0 0.001
EDGE_SE2 2.0 A1 A2 1.0 0.0 0.0 0.01 0.0 0.0 0.01 0.0 0.001
EDGE_RANGE 1.0 A1 L0 9.8 0.04
EDGE_RANGE 2.0 A2 L1 9.4 0.04
EDGE_RANGE 2.0 A2 L2 5.8 0.04
"""


def _write(tmp_path: Path, text: str = TEXT) -> Path:
    path = tmp_path / "graph.pyfg"
    path.write_text(text)
    return path


def test_landmark_priors_are_the_logs_fixed_beacons(tmp_path: Path) -> None:
    path = _write(tmp_path)
    assert check_log(path) == path
    log = read_log(path)
    assert isinstance(log.topic_map, TopicMap)
    # sigma = sqrt(0.25) exactly; the anisotropic L1 at its larger axis, sqrt(0.16); L2 has no prior: no beacon.
    assert [(b.name, b.north, b.east, b.depth, b.sigma_m) for b in log.topic_map.beacons] == [
        ("L0", 10.0, -4.0, None, 0.5),
        ("L1", -3.0, 8.0, None, math.sqrt(0.16)),
    ]
    lines = log.report.lines()
    assert "landmark L0 is a fixed beacon at north 10, east -4 (sigma 0.5 m)" in lines
    assert "L1's prior is not isotropic; held at its largest sigma, 0.4 m" in lines
    assert "3 landmark positions (VERTEX_XY) have no coopnav record; not converted" in lines
    assert not any("VERTEX_XY:PRIOR" in line for line in lines)  # used, so not listed as unconverted
    kinds: list[type] = [GroundTruth, NavSample, GroundTruth, NavSample, RangeMeasurement]
    kinds += [GroundTruth, NavSample, RangeMeasurement, RangeMeasurement]
    assert [type(r) for r in log.records] == kinds
    assert log.of_type(RangeMeasurement)[0] == RangeMeasurement(1.0, "A", "L0", 9.8, 0.2)


def test_records_to_graph_writes_each_beacons_prior_with_its_sigma() -> None:
    records: list[Message] = [NavSample(float(t), "auv", float(t), 0.0, 0.0, 0.0, 1.0) for t in range(3)]
    records += [RangeMeasurement(1.5, "auv", "buoy", 9.0, 0.3), RangeMeasurement(0.5, "auv", "pinger", 4.0, 0.3)]
    beacons = {"buoy": (10.0, -4.0), "pinger": (0.0, 4.0)}
    graph, _ = records_to_graph(records, OdometryNoise(0.1, 0.01), beacons, {"buoy": 0.5})
    # Landmarks by sorted name (buoy L0, pinger L1); each prior from its first range's time; pinger's sigma
    # is the topic map's default for a survey (1 mm).
    assert [(p.t, p.name, p.x, p.y, p.covariance) for p in graph.landmark_priors] == [
        (1.5, "L0", 10.0, -4.0, (0.25, 0.0, 0.25)),
        (0.5, "L1", 0.0, 4.0, (1e-6, 0.0, 1e-6)),
    ]
    where, sigmas, notes = landmark_fixes(parse_pyfg(format_pyfg(graph), "g.pyfg"))
    assert where == {"L0": (10.0, -4.0), "L1": (0.0, 4.0)}
    assert sigmas == {"L0": 0.5, "L1": math.sqrt(1e-6)}
    assert notes == []


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("VERTEX_XY:PRIOR 0.0 L0 10.0 -4.0 0.25 0.0 0.25", r"two VERTEX_XY:PRIOR on L0: its position is given twice"),
        (
            "VERTEX_XY:PRIOR 0.0 L2 5.0 5.0 0.25 0.5 0.25",
            r"L2: covariance \(0.25, 0.5, 0.25\) is not positive",
        ),
        ("VERTEX_XY:PRIOR 0.0 L2 5.0 5.0 0.0 0.0 0.0", r"L2: covariance \(0.0, 0.0, 0.0\) is not positive"),
        ("VERTEX_XY:PRIOR 0.0 L2 5e9 5.0 0.25 0.0 0.25", r"graph.pyfg: VERTEX_XY:PRIOR L2: beacons.L2.north="),
    ],
)
def test_bad_landmark_priors_are_one_line(tmp_path: Path, extra: str, message: str) -> None:
    with pytest.raises(LogFormatError, match=message) as info:
        read_log(_write(tmp_path, TEXT + extra + "\n"))
    assert "\n" not in str(info.value)


def test_a_topic_map_is_refused_for_a_pyfg_log(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"a PyFG file carries its own record types, so no topic map applies"):
        read_log(_write(tmp_path), TopicMap())

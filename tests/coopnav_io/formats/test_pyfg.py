"""PyFG: exact write/read round trips, a hand-written file's numbers, records <-> graph, one-line errors."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.errors import ConfigError, LogFormatError
from coopnav.io.formats.pyfg import format_pyfg, parse_pyfg, read_pyfg, write_pyfg
from coopnav.io.formats.pyfg_graph import (
    LandmarkEdge,
    LandmarkPrior,
    LandmarkVertex,
    PoseEdge,
    PosePrior,
    PoseVertex,
    PyfgGraph,
    RangeEdge,
)
from coopnav.io.formats.pyfg_records import graph_to_records, records_to_graph
from coopnav.io.formats.pyfg_steps import OdometryNoise
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, StatusReport

T = TypeVar("T")

# Finite floats of any magnitude and sign (-0.0, subnormals, 1e300): repr must carry each exactly.
_REALS = st.floats(allow_nan=False, allow_infinity=False)
_POSITIVE = st.floats(min_value=5e-324, allow_infinity=False)
_ROBOT = st.sampled_from("ABK")
_INDEX = st.integers(0, 10_000)
_POSE = st.builds(lambda c, i: f"{c}{i}", _ROBOT, _INDEX)
_LANDMARK = st.builds(lambda i: f"L{i}", _INDEX)
_COV6 = st.tuples(*[_REALS] * 6)
_COV3 = st.tuples(*[_REALS] * 3)


def _some(cls: Callable[..., T], *fields: st.SearchStrategy[Any], n: int) -> st.SearchStrategy[tuple[T, ...]]:
    return st.lists(st.builds(cls, *fields), max_size=n).map(tuple)


@st.composite
def graphs(draw: st.DrawFn) -> PyfgGraph:
    names = draw(st.lists(_POSE, unique=True, max_size=6))
    landmarks = draw(st.lists(_LANDMARK, unique=True, max_size=3))
    distance = st.floats(min_value=0.0, allow_infinity=False)
    return PyfgGraph(
        poses=tuple(PoseVertex(draw(_REALS), n, draw(_REALS), draw(_REALS), draw(_REALS)) for n in names),
        landmarks=tuple(LandmarkVertex(n, draw(_REALS), draw(_REALS)) for n in landmarks),
        pose_priors=draw(_some(PosePrior, _REALS, _POSE, _REALS, _REALS, _REALS, _COV6, n=2)),
        landmark_priors=draw(_some(LandmarkPrior, _REALS, _LANDMARK, _REALS, _REALS, _COV3, n=2)),
        pose_edges=draw(_some(PoseEdge, _REALS, _POSE, _POSE, _REALS, _REALS, _REALS, _COV6, n=4)),
        landmark_edges=draw(_some(LandmarkEdge, _REALS, _POSE, _LANDMARK, _REALS, _REALS, _COV3, n=2)),
        ranges=draw(_some(RangeEdge, _REALS, _POSE, st.one_of(_POSE, _LANDMARK), distance, _POSITIVE, n=4)),
    )


@settings(derandomize=True, deadline=None, max_examples=100)
@given(graphs())
def test_write_then_read_is_exact(graph: PyfgGraph) -> None:
    # repr gives the shortest decimal that reads back as the same float64, so the round trip is bit-exact:
    # equality here is stronger than the 1e-9 the issue asks for.
    back = parse_pyfg(format_pyfg(graph), "g.pyfg")
    assert back == graph
    assert format_pyfg(back) == format_pyfg(graph)


def test_write_pyfg_then_read_pyfg_through_files(tmp_path: Path) -> None:
    graph = parse_pyfg(SNIPPET, "snippet")
    path = write_pyfg(tmp_path / "g.pyfg", graph)
    assert read_pyfg(path) == graph
    assert path.read_text().splitlines()[0].startswith("VERTEX_SE2 ")  # PyFactorGraph tells 2D from line 1


# A robot A that turns to face east, then drives 2 m forward; a landmark; a range to it.
SNIPPET = """\
# comments and blank lines are allowed on reading

VERTEX_SE2 0.0 A0 0.0 0.0 0.0
VERTEX_SE2 1.0 A1 1.0 0.0 1.5707963267948966
VERTEX_SE2 3.0 A2 1.1 2.0 1.5707963267948966
VERTEX_XY L0 10.0 -4.0
VERTEX_SE2:PRIOR 0.0 A0 0.5 0.0 0.0 0.01 0.0 0.0 0.02 0.0 0.04
EDGE_SE2 0.0 A0 A1 1.0 0.0 1.5707963267948966 0.01 0.0 0.0 0.01 0.0 0.0001
EDGE_SE2 1.0 A1 A2 2.0 0.0 0.0 0.01 0.0 0.0 0.01 0.0 0.0001
EDGE_SE2 3.0 A2 A0 -1.0 2.0 0.0 0.01 0.0 0.0 0.01 0.0 0.0001
EDGE_RANGE 2.5 A2 L0 9.5 0.0625
"""


def test_a_hand_written_file_reads_as_the_numbers_it_holds() -> None:
    graph = parse_pyfg(SNIPPET, "snippet")
    assert graph.robots() == ["A"]
    assert graph.landmarks == (LandmarkVertex("L0", 10.0, -4.0),)
    # The upper triangle row by row: c_xx c_xy c_xt c_yy c_yt c_tt.
    assert graph.pose_priors[0].covariance == (0.01, 0.0, 0.0, 0.02, 0.0, 0.04)
    assert [e.is_odometry for e in graph.pose_edges] == [True, True, False]
    assert graph.ranges == (RangeEdge(2.5, "A2", "L0", 9.5, 0.0625),)

    records, notes = graph_to_records(graph)
    dr = [r for r in records if isinstance(r, NavSample)]
    truth = [r for r in records if isinstance(r, GroundTruth)]
    (rng,) = [r for r in records if isinstance(r, RangeMeasurement)]
    assert rng == RangeMeasurement(2.5, "A", "L0", 9.5, 0.25)  # sigma = sqrt(variance 0.0625)
    assert [(g.t, g.north, g.east, g.heading) for g in truth] == [
        (0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, math.pi / 2), (3.0, 1.1, 2.0, math.pi / 2)]  # fmt: skip
    # DR starts at the prior (north 0.5), turns to heading pi/2 (east: x = north, y = east, theta = heading)
    # and so its 2 m forward step goes east, over 2 s (1 m/s).
    tol = float_tolerance(scale=2.5, n_ops=LIBM_ULPS + 4)  # a cos/sin of pi/2 times 2 m, plus 2 sums
    assert [s.t for s in dr] == [0.0, 1.0, 3.0]
    assert [s.north for s in dr] == pytest.approx([0.5, 1.5, 1.5], abs=tol)
    assert [s.east for s in dr] == pytest.approx([0.0, 0.0, 2.0], abs=tol)
    assert [s.heading for s in dr] == pytest.approx([0.0, math.pi / 2, math.pi / 2], abs=tol)
    assert [s.speed for s in dr] == pytest.approx([0.0, 1.0, 1.0], abs=tol)
    assert all(s.depth == 0.0 for s in dr)
    assert notes == [
        "1 loop closures (EDGE_SE2 between non-successive poses) have no coopnav record; not converted",
        "1 landmark positions (VERTEX_XY) have no coopnav record; not converted",
    ]


def _fleet() -> list[Message]:
    records: list[Message] = []
    for i in range(30):
        t = 2.0 * i
        for vehicle, north, heading in (("fv", 0.0, 0.3 + 0.2 * i), ("lv", 80.0, -2.9 - 0.15 * i)):
            n, e = north + 3.0 * math.cos(heading) * i, -40.0 + 3.0 * math.sin(heading) * i
            records.append(NavSample(t, vehicle, n, e, 5.0, math.remainder(heading, 2 * math.pi), 1.5))
            records.append(GroundTruth(t, vehicle, n + 0.5, e - 0.25, 5.0, math.remainder(heading, 2 * math.pi)))
        records.append(RangeMeasurement(t + 0.4, "fv", "lv", 50.0 + i, 0.3))
        records.append(RangeMeasurement(t + 1.2, "lv", "buoy", 20.0 + i, 0.5))
    records.append(StatusReport(1.0, 1.5, "lv", 0.0, 0.0, 0.0, 0.0, 1.0))
    return records


def test_records_to_pyfg_to_records_keeps_dr_truth_and_ranges() -> None:
    records = _fleet()
    graph, notes = records_to_graph(records, OdometryNoise(0.1, 0.01), {"buoy": (12.0, -7.0)})
    assert "vehicle 'fv' is robot A" in notes
    assert "beacon 'buoy' is landmark L0" in notes
    assert "1 StatusReport records have no PyFG line; not converted" in notes
    back, _ = graph_to_records(parse_pyfg(format_pyfg(graph), "fleet.pyfg"))
    names = {"fv": "A", "lv": "B", "buoy": "L0"}
    for cls in (NavSample, GroundTruth):
        original = sorted((r for r in records if isinstance(r, cls)), key=lambda r: (r.vehicle, r.t))
        got = sorted((r for r in back if isinstance(r, cls)), key=lambda r: (r.vehicle, r.t))
        assert [(names[o.vehicle], o.t) for o in original] == [(g.vehicle, g.t) for g in got]
        # Each DR step is one relative() and one compose(): a cos and a sin each, and about 12
        # products and sums, per step along the 30-step chain; the scale is the farthest coordinate
        # plus the path length, since a step's heading rounding swings all later steps.
        tol = float_tolerance(scale=100.0 + 30 * 3.0, n_ops=30 * (4 * LIBM_ULPS + 12))
        for o, g in zip(original, got, strict=True):
            assert (g.north, g.east) == pytest.approx((o.north, o.east), abs=tol)
            assert math.remainder(g.heading - o.heading, 2 * math.pi) == pytest.approx(0.0, abs=tol)
    ranges = sorted((r for r in back if isinstance(r, RangeMeasurement)), key=lambda r: r.t)
    expected = sorted((r for r in records if isinstance(r, RangeMeasurement)), key=lambda r: r.t)
    assert [(r.t, r.src, r.dst, r.range_m) for r in ranges] == [
        (r.t, names[r.src], names[r.dst], r.range_m) for r in expected]  # fmt: skip
    # sqrt of a correctly rounded square: within one rounding of the sigma.
    assert [r.sigma_m for r in ranges] == pytest.approx([r.sigma_m for r in expected], abs=float_tolerance(1.0, 2))
    # Each range is attached to the pose nearest its time (DR every 2 s: 0.4 s -> pose i, 1.2 s -> i + 1).
    assert [r.a for r in graph.ranges[:2]] == ["A0", "B1"]


def test_a_beacon_without_a_position_is_one_line() -> None:
    with pytest.raises(
        ConfigError,
        match=r"^beacon 'buoy' .* no known position; give --beacon buoy=NORTH,EAST or a \[beacons\.buoy\] table in "
        r"the log's topic map$",
    ):
        records_to_graph(_fleet(), OdometryNoise(0.1, 0.01))


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("EDGE_SE2 0.0 A0 A1 1.0 0.0", r"g.pyfg:2: EDGE_SE2 has 5 fields, expected 12; the line is truncated"),
        ("VERTEX_SE2 1.0 A1 nan 0.0 0.0", r"g.pyfg:2: 'nan' is not finite; repair or remove the line$"),
        ("VERTEX_SE2 1.0 A1 1,5 0.0 0.0", r"g.pyfg:2: '1,5' is not a number"),
        ("EDGE_RANGE 1.0 A0 L0 3.0 0.0", r"g.pyfg:2: range variance 0.0 must be > 0"),
        ("EDGE_RANGE 1.0 A0 L0 -3.0 0.1", r"g.pyfg:2: range distance -3.0 is negative"),
        ("VERTEX_SE2 1.0 robot1 0.0 0.0 0.0", r"g.pyfg:2: 'robot1' is not a PyFG variable name"),
        ("VERTEX_SE2 1.0 L1 0.0 0.0 0.0", r"g.pyfg:2: 'L1' names a landmark \(L\) where a pose is expected"),
        ("VERTEX_SE3:QUAT 1.0 A1 0 0 0 0 0 0 1", r"g.pyfg:2: VERTEX_SE3:QUAT is a 3D PyFG line; coopnav reads planar"),
        ("EDGE_BEARING 1.0 A0 L0 0.3", r"g.pyfg:2: unknown PyFG tag 'EDGE_BEARING'; use one of VERTEX_SE2, "),
        ("VERTEX_SE2 0.0 A0 0.0 0.0 0.0", r"g.pyfg:2: A0 is declared again \(first at line 1\); keep one$"),
    ],
)
def test_bad_lines_are_one_line_errors_naming_file_and_line(line: str, message: str) -> None:
    with pytest.raises(LogFormatError, match=message) as info:
        parse_pyfg(f"VERTEX_SE2 0.0 A0 0.0 0.0 0.0\n{line}\n", "g.pyfg")
    assert "\n" not in str(info.value)


def test_a_broken_chain_is_one_line() -> None:
    graph = parse_pyfg("VERTEX_SE2 0.0 A0 0.0 0.0 0.0\nVERTEX_SE2 1.0 A1 1.0 0.0 0.0\n", "g.pyfg")
    with pytest.raises(LogFormatError, match=r"^no EDGE_SE2 A0 A1: robot A's odometry chain is broken there; add"):
        graph_to_records(graph)
    graph = parse_pyfg("VERTEX_SE2 0.0 A0 0.0 0.0 0.0\nVERTEX_SE2 1.0 A2 1.0 0.0 0.0\n", "g.pyfg")
    with pytest.raises(LogFormatError, match=r"^robot A's poses skip A1 \(next is A2\); a chain needs every pose$"):
        graph_to_records(graph)


def test_reading_goes_through_the_input_door(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match=r"PyFG file .*missing.pyfg.*check the path$"):
        read_pyfg(tmp_path / "missing.pyfg")
    bad = tmp_path / "bad.pyfg"
    bad.write_bytes(b"VERTEX_SE2 0.0 A0 0.0 0.0 \xff\n")
    with pytest.raises(LogFormatError, match=r"is not UTF-8 text \(line 1, column 27: byte 0xff\)"):
        read_pyfg(bad)


def test_vertices_hold_the_truth_interpolated_at_each_dr_time() -> None:
    dr = [NavSample(t, "auv", t, 0.0, 0.0, 0.0, 1.0) for t in (0.0, 2.0, 6.0)]
    # Across the +-pi seam: the heading is interpolated the short way round (2.9 -> -3.0 + 2 pi).
    truth = [GroundTruth(0.0, "auv", 0.0, 0.0, 0.0, 2.9), GroundTruth(4.0, "auv", 4.0, 8.0, 0.0, -3.0)]
    graph, notes = records_to_graph([*dr, *truth], OdometryNoise(0.1, 0.01))
    tol = float_tolerance(scale=2 * math.pi, n_ops=8)  # one unwrap, one interpolation (4 ops), one wrap
    a0, a1, a2 = graph.poses
    assert (a0.x, a0.y) == (0.0, 0.0)
    assert a0.theta == pytest.approx(2.9, abs=tol)
    assert (a1.x, a1.y) == pytest.approx((2.0, 4.0), abs=tol)
    assert a1.theta == pytest.approx((2.9 + (2 * math.pi - 3.0)) / 2, abs=tol)
    assert (a2.x, a2.y, a2.theta) == (6.0, 0.0, 0.0)  # after the truth ends: the DR pose, and said so
    assert "1 poses have no truth at their time; their VERTEX_SE2 holds the DR pose" in notes

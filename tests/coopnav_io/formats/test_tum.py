"""TUM trajectories: the ENU frame written for evo, write/read round trips, one-line errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.errors import LogFormatError
from coopnav.io.formats.tum import format_tum, parse_tum, read_tum, read_tum_directory, tum_line, write_tum
from coopnav.messages import GroundTruth, NavSample

#: Heading -> yaw -> half angle -> sin, cos -> atan2 -> heading: three trig calls and four sums.
HEADING_TOL = float_tolerance(scale=2 * math.pi, n_ops=3 * LIBM_ULPS + 4)


def test_a_pose_is_written_in_enu_with_the_yaw_about_up() -> None:
    # North 10, east 20, depth 3, heading 0 (north): ENU x = east, y = north, z = -depth, yaw 90 deg.
    t, x, y, z, qx, qy, qz, qw = map(float, tum_line(1.5, 10.0, 20.0, 3.0, 0.0).split())
    assert (t, x, y, z, qx, qy) == (1.5, 20.0, 10.0, -3.0, 0.0, 0.0)
    assert (qz, qw) == pytest.approx((math.sin(math.pi / 4), math.cos(math.pi / 4)), abs=HEADING_TOL)
    # Heading east (pi/2) is yaw 0 in ENU: the identity quaternion.
    *_, qz, qw = map(float, tum_line(0.0, 0.0, 0.0, 0.0, math.pi / 2).split())
    assert (qz, qw) == pytest.approx((0.0, 1.0), abs=HEADING_TOL)


_COORD = st.floats(-1e6, 1e6)
_HEADING = st.floats(-math.pi, math.pi, exclude_max=True)


@settings(derandomize=True, deadline=None, max_examples=100)
@given(st.lists(st.tuples(st.floats(0, 1e9), _COORD, _COORD, st.floats(0, 1e4), _HEADING), max_size=8))
def test_write_then_read_gives_the_track_back(poses: list[tuple[float, float, float, float, float]]) -> None:
    track = [GroundTruth(t, "auv", n, e, d, h) for t, n, e, d, h in poses]
    back = parse_tum(format_tum(track), "auv.tum", "auv")
    expected = sorted(track, key=lambda g: g.t)
    # Positions and times are written with repr and only negated: exact.
    assert [(g.t, g.north, g.east, g.depth) for g in back] == [(g.t, g.north, g.east, g.depth) for g in expected]
    for g, o in zip(back, expected, strict=True):
        assert math.remainder(g.heading - o.heading, 2 * math.pi) == pytest.approx(0.0, abs=HEADING_TOL)


def test_files_and_directories_round_trip(tmp_path: Path) -> None:
    dr = [NavSample(float(i), "fv", i * 1.5, -i * 0.5, 2.0, 0.25, 1.5) for i in range(5)]
    write_tum(tmp_path / "tracks" / "fv.tum", dr)
    write_tum(tmp_path / "tracks" / "lv.tum", [GroundTruth(0.0, "lv", 1.0, 2.0, 0.0, -1.0)])
    (tmp_path / "tracks" / "notes.txt").write_text("not a trajectory")
    truth = read_tum_directory(tmp_path / "tracks")
    assert sorted({g.vehicle for g in truth}) == ["fv", "lv"]
    assert [(g.north, g.east) for g in truth if g.vehicle == "fv"] == [(s.north, s.east) for s in dr]
    assert read_tum(tmp_path / "tracks" / "lv.tum", "other")[0].vehicle == "other"


def test_comments_and_any_unit_quaternion_are_read() -> None:
    # evo's own files start with a comment; a yaw of 180 deg (qz = 1) is heading -90 deg (west).
    (g,) = parse_tum("# timestamp tx ty tz qx qy qz qw\n\n5 1 2 -3 0 0 2 0\n", "x.tum", "v")
    assert (g.t, g.north, g.east, g.depth) == (5.0, 2.0, 1.0, 3.0)
    assert g.heading == pytest.approx(-math.pi / 2, abs=HEADING_TOL)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("1 2 3 4 0 0 0", r"^x.tum:2: 7 fields, expected 8 \(timestamp tx ty tz qx qy qz qw\); the line is truncated"),
        ("1 2 nan 4 0 0 0 1", r"^x.tum:2: 'nan' is not finite; repair or remove the line$"),
        ("1 2 abc 4 0 0 0 1", r"^x.tum:2: 'abc' is not a number; repair or remove the line$"),
        ("1 2 3 4 0 0 0 0", r"^x.tum:2: the quaternion \(0.0, 0.0, 0.0, 0.0\) is zero; give a unit quaternion$"),
    ],
)
def test_bad_lines_are_one_line_errors(line: str, message: str) -> None:
    with pytest.raises(LogFormatError, match=message):
        parse_tum(f"0 0 0 0 0 0 0 1\n{line}\n", "x.tum", "v")


def test_a_directory_without_tum_files_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match=r"no \.tum files in the directory; give <vehicle>\.tum files$"):
        read_tum_directory(tmp_path)
    with pytest.raises(LogFormatError, match=r"TUM trajectory .*nope.tum.*check the path$"):
        read_tum(tmp_path / "nope.tum", "v")

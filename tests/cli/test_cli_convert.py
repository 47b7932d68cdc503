"""``coopnav convert``: bag, JSONL, PyFG and TUM round trips through the CLI; refusals are one line."""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from filetree import digest
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.cli.main import main
from coopnav.io.formats.pyfg import read_pyfg
from coopnav.io.formats.tum import read_tum, read_tum_directory
from coopnav.io.log import read_log
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

#: A heading through TUM: heading -> half yaw -> sin, cos -> atan2 -> heading (3 trig calls, 4 sums).
HEADING_TOL = float_tolerance(scale=2 * math.pi, n_ops=3 * LIBM_ULPS + 4)
SIGMAS = ["--odom-sigma", "0.1", "--heading-sigma", "0.01"]


def _records() -> Iterator[Message]:
    for i in range(12):
        t = float(i)
        for vehicle, north, heading in (("fv", 0.0, 0.4 + 0.1 * i), ("lv", 60.0, -2.0 - 0.1 * i)):
            n, e = north + 1.5 * i * math.cos(heading), 5.0 + 1.5 * i * math.sin(heading)
            yield GroundTruth(t, vehicle, n + 0.3, e - 0.2, 4.0, heading)
            yield NavSample(t, vehicle, n, e, 4.0, heading, 1.5)
        yield RangeMeasurement(t + 0.5, "fv", "lv", 55.0 - i, 0.2)


@pytest.fixture
def jsonl(tmp_path: Path) -> Path:
    path = tmp_path / "in" / "mission.jsonl"
    with MissionLogWriter(path, {"test": "convert"}) as log:
        for record in _records():
            log.write(record)
    return path


def one_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("coopnav convert: error: ")
    return lines[0].removeprefix("coopnav convert: error: ")


def test_bag_to_tum_to_truth_round_trip(jsonl: Path, tmp_path: Path) -> None:
    before = digest(jsonl)
    assert main(["convert", str(jsonl), str(tmp_path / "m.bag")]) == 0
    assert main(["convert", str(tmp_path / "m.bag"), str(tmp_path / "truth"), "--track", "truth"]) == 0
    assert sorted(p.name for p in (tmp_path / "truth").iterdir()) == ["fv.tum", "lv.tum"]
    truth = read_tum_directory(tmp_path / "truth")
    expected = [r for r in _records() if isinstance(r, GroundTruth)]
    key = lambda g: (g.vehicle, g.t)  # noqa: E731
    # The bag stores float64 positions and times, TUM writes repr: both exact; the heading goes through trig.
    got, want = sorted(truth, key=key), sorted(expected, key=key)
    assert [(g.vehicle, g.t, g.north, g.east, g.depth) for g in got] == [
        (g.vehicle, g.t, g.north, g.east, g.depth) for g in want]  # fmt: skip
    assert all(
        abs(math.remainder(g.heading - w.heading, 2 * math.pi)) <= HEADING_TOL for g, w in zip(got, want, strict=True)
    )
    assert digest(jsonl) == before


def test_tum_to_bag_and_back(jsonl: Path, tmp_path: Path) -> None:
    assert main(["convert", str(jsonl), str(tmp_path / "fv.tum"), "--vehicle", "fv", "--track", "truth"]) == 0
    assert main(["convert", str(tmp_path / "fv.tum"), str(tmp_path / "t.mcap")]) == 0
    log = read_log(tmp_path / "t.mcap")
    assert {type(r) for r in log.records} == {GroundTruth}
    assert main(["convert", str(tmp_path / "t.mcap"), str(tmp_path / "back.tum"), "--track", "truth"]) == 0
    assert read_tum(tmp_path / "back.tum", "fv") == read_tum(tmp_path / "fv.tum", "fv")


def test_jsonl_to_pyfg_and_back(jsonl: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["convert", str(jsonl), str(tmp_path / "g.pyfg"), *SIGMAS]) == 0
    err = capsys.readouterr().err
    assert "coopnav convert: vehicle 'fv' is robot A" in err
    graph = read_pyfg(tmp_path / "g.pyfg")
    assert graph.robots() == ["A", "B"]
    assert len(graph.ranges) == 12
    assert graph.pose_priors[0].covariance == (0.1**2, 0.0, 0.0, 0.1**2, 0.0, 0.01**2)
    assert main(["convert", str(tmp_path / "g.pyfg"), str(tmp_path / "back.jsonl")]) == 0
    back = read_log(tmp_path / "back.jsonl")
    assert {r.vehicle for r in back.of_type(NavSample)} == {"A", "B"}
    assert len(back.of_type(RangeMeasurement)) == 12


def test_an_existing_output_is_refused_unless_overwrite(jsonl: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    for name in ("m.bag", "m.jsonl", "m.db3", "dir"):
        out = tmp_path / name
        assert main(["convert", str(jsonl), str(out)]) == 0
        before = digest(out if name != "m.db3" else tmp_path / "m")
        capsys.readouterr()
        assert main(["convert", str(jsonl), str(out)]) == 1
        assert "exist" in one_error(capsys)
        assert digest(out if name != "m.db3" else tmp_path / "m") == before
        assert main(["convert", str(jsonl), str(out), "--overwrite"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "in", "m", "m.bag", "m.jsonl"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["{tmp}/out.txt"], r"^OUT .*out\.txt: cannot write \.txt files; write a \.bag/\.db3/\.mcap bag, "),
        (["{tmp}/g.pyfg"], r"^PyFG needs each odometry edge's covariance, .*give --odom-sigma M and --heading-sigma"),
        (["{tmp}/x.tum"], r"^a \.tum file holds one vehicle; IN has dr tracks of fv, lv: give --vehicle NAME"),
        (["{log}", "--overwrite"], r"^OUT .*mission\.jsonl is \(inside\) the input .*; choose another path$"),
        (["{tmp}/g.pyfg", *SIGMAS, "--beacon", "b=1"], r"^--beacon 'b=1': give NAME=NORTH,EAST in metres"),
        (["{tmp}/o.bag", "--topics", "{tmp}/map.toml"], r"^cannot read topic map .*map\.toml.*check the path$"),
        (["{tmp}/g.pyfg", "--odom-sigma", "-1", "--heading-sigma", "0.1"], r"^--odom-sigma=-1.0 m must be > 0"),
        (
            ["{tmp}/o.bag", "--track", "truth"],
            r"^--track applies to TUM output only, and OUT .*o\.bag is bag; drop it$",
        ),
        (
            ["{tmp}/o.bag", "--odom-sigma", "1"],
            r"^--odom-sigma applies to PyFG output only, and OUT .* is bag; drop it$",
        ),
        (["{tmp}/g.pyfg", *SIGMAS, "--beacon", "b=1,1e300"], r"^--beacon b east=1e\+300 m"),
    ],
)
def test_refusals_are_one_line(jsonl: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               extra: list[str], message: str) -> None:  # fmt: skip
    before = digest(jsonl.parent)
    args = [a.format(tmp=tmp_path, log=jsonl) for a in extra]
    assert main(["convert", str(jsonl), *args]) == 1
    assert re.search(message, one_error(capsys))
    assert digest(jsonl.parent) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in"]


def test_tum_truth_cannot_make_a_pyfg_graph(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a.tum").write_text("0 0 0 0 0 0 0 1\n")
    assert main(["convert", str(tmp_path / "a.tum"), str(tmp_path / "g.pyfg"), *SIGMAS]) == 1
    assert one_error(capsys).endswith("has no DR (NavSample) records, and a PyFG graph is built on odometry; "
                                      "convert a log with DR (a bag, a JSONL log or a PyFG file)")  # fmt: skip


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("bad.pyfg", "VERTEX_SE2 0.0 A0 0.0 0.0\n", r"bad\.pyfg:1: VERTEX_SE2 has 4 fields, expected 5; the line is"),
        ("bad.pyfg", "VERTEX_SE2 0.0 A0 0.0 nan 0.0\n", r"bad\.pyfg:1: 'nan' is not finite; repair or remove the line"),
        ("bad.pyfg", "FOO 1 2\n", r"bad\.pyfg:1: unknown PyFG tag 'FOO'; use one of VERTEX_SE2, VERTEX_XY"),
        ("bad.tum", "0 0 0 0 0 0 0 1\n1 2 3\n", r"bad\.tum:2: 3 fields, expected 8"),
    ],
)
def test_bad_inputs_are_one_line_naming_file_and_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                      name: str, text: str, message: str) -> None:  # fmt: skip
    (tmp_path / name).write_text(text)
    before = digest(tmp_path / name)
    assert main(["convert", str(tmp_path / name), str(tmp_path / "out.jsonl")]) == 1
    assert re.search(message, one_error(capsys))
    assert digest(tmp_path / name) == before
    assert not (tmp_path / "out.jsonl").exists()

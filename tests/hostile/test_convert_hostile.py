"""Hostile inputs and outputs of ``coopnav convert``: each refusal is one line, no input is touched."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from filetree import digest

from coopnav.cli.main import main
from coopnav.errors import LogFormatError
from coopnav.io.formats.pyfg import read_pyfg
from coopnav.io.formats.pyfg_records import graph_to_records
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import NavSample

GRAPH = "VERTEX_SE2 0.0 A0 0.0 0.0 0.0\nVERTEX_SE2 1.0 A1 1.0 0.0 0.0\nEDGE_SE2 1.0 A0 A1 1.0 0.0 0.0 1 0 0 1 0 1\n"


def one_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0].removeprefix("coopnav convert: error: ")


@pytest.fixture
def graph(tmp_path: Path) -> Path:
    path = tmp_path / "in" / "g.pyfg"
    path.parent.mkdir()
    path.write_text(GRAPH)
    return path


def test_a_fifo_named_pyfg_is_refused_without_blocking(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    os.mkfifo(tmp_path / "pipe.pyfg")
    assert main(["convert", str(tmp_path / "pipe.pyfg"), str(tmp_path / "o.jsonl")]) == 1
    assert "a FIFO (named pipe)" in one_error(capsys)


def test_binary_bytes_in_a_pyfg_are_one_line(graph: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    graph.write_bytes(GRAPH.encode() + b"\x00\xff\xfe garbage\n")
    before = digest(graph)
    assert main(["convert", str(graph), str(tmp_path / "o.jsonl")]) == 1
    assert "is not UTF-8 text (line 4" in one_error(capsys)
    assert digest(graph) == before


def test_a_byte_order_mark_is_read_past(graph: Path) -> None:
    graph.write_bytes(b"\xef\xbb\xbf" + GRAPH.encode())
    assert len(read_pyfg(graph).poses) == 2


def test_a_symlink_loop_as_out_is_one_line(graph: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    loop = tmp_path / "loop.jsonl"
    loop.symlink_to(loop)
    assert main(["convert", str(graph), str(loop)]) == 1
    assert one_error(capsys).endswith("a symbolic link loop on the way; choose a path without one")


def test_an_over_long_out_name_is_one_line(graph: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["convert", str(graph), str(tmp_path / ("x" * 300 + ".jsonl"))]) == 1
    assert "longer than the 255 a file system allows; choose a shorter name" in one_error(capsys)


def test_out_inside_a_ros2_input_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str], graph: Path) -> None:
    assert main(["convert", str(graph), str(tmp_path / "bag.db3")]) == 0
    before = digest(tmp_path / "bag")
    assert main(["convert", str(tmp_path / "bag"), str(tmp_path / "bag" / "x.jsonl")]) == 1
    assert "is (inside) the input" in one_error(capsys)
    assert digest(tmp_path / "bag") == before


def test_a_directory_with_neither_bag_nor_tum_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "d").mkdir()
    assert main(["convert", str(tmp_path / "d"), str(tmp_path / "o.jsonl")]) == 1
    assert one_error(capsys).endswith("no .tum files in the directory; give <vehicle>.tum files")


def test_a_duplicate_odometry_edge_is_refused(graph: Path) -> None:
    graph.write_text(GRAPH + GRAPH.splitlines()[-1] + "\n")
    with pytest.raises(LogFormatError, match=r"^two EDGE_SE2 A0 A1: robot A's odometry is given twice; keep one$"):
        graph_to_records(read_pyfg(graph))


def test_a_vehicle_name_that_is_no_file_name_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with MissionLogWriter(tmp_path / "in.jsonl", {}) as log:
        log.write(NavSample(0.0, "../evil", 0.0, 0.0, 0.0, 0.0, 0.0))
    assert main(["convert", str(tmp_path / "in.jsonl"), str(tmp_path / "out")]) == 1
    assert "vehicle '../evil' cannot name a file" in one_error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.jsonl"]

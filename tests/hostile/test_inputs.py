"""Hostile inputs (issue 14): every input path goes through one door, every TOML/JSON text through one parser.

Each test reproduces what a hostile user did (a FIFO for a file, a symlink
loop, a 300-character name, a nesting bomb, a 5000-digit integer, a stray
byte, a BOM, a bag with flipped bytes) and asserts the answer is one line, a
non-zero exit code and no traceback, and that the input is left as it was.
"""

from __future__ import annotations

import builtins
import io
import os
import random
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from filetree import digest

from coopnav.cli.main import main
from coopnav.errors import ConfigError, LogFormatError
from coopnav.io.bags import BagWriter, load_topic_map
from coopnav.io.bags.bagfile import MAX_METADATA_BYTES
from coopnav.io.configfile import MAX_CONFIG_BYTES, load_toml
from coopnav.io.estimatorfile import estimator_configs_from_file
from coopnav.io.log import read_log
from coopnav.io.missionlog import read_mission_log
from coopnav.io.parsing import MAX_DEPTH, parse_json, parse_toml
from coopnav.messages import NavSample
from sim.paths import SCENARIOS_DIR
from sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]
SAMPLE_BAG = REPO / "datasets" / "sample-ftl" / "mission.bag"
BOMB_LEVELS = 100_000  # what the hostile user tried: far past the interpreter's recursion limit
BOM = b"\xef\xbb\xbf"
TOPIC_MAP = '[vehicles.lv]\ndr = "/lv/odom"\n'
ESTIMATOR_CONFIG = "[estimator.fg-batch.prior]\norigin_sigma_m = 100.0\n"
HEADER = '{"format":"coopnav-missionlog","version":1,"metadata":{}}'
RECORD = '{"type":"NavSample","t":1.0,"vehicle":"lv","north":0.0,"east":0.0,"depth":0.0,"heading":0.0,"speed":0.0}'


def one_error(capsys: pytest.CaptureFixture[str], argv: list[str]) -> str:
    """Run the CLI, require exit 1 and exactly one stderr line without a traceback, and return that line."""
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"coopnav {argv[0]}: error: ")
    return lines[0]


def write_jsonl(path: Path, *lines: str, prefix: bytes = b"") -> Path:
    path.write_bytes(prefix + "".join(line + "\n" for line in lines).encode())
    return path


@pytest.fixture
def no_open_of(monkeypatch: pytest.MonkeyPatch) -> Callable[[Path], None]:
    """Fail the test if a given path is ever opened: the door must refuse it with ``os.stat`` first."""
    guarded: list[str] = []
    real_open, real_os_open = builtins.open, os.open

    def refuse(file: Any) -> None:
        if isinstance(file, str | os.PathLike) and os.path.abspath(os.fspath(file)) in guarded:
            raise AssertionError(f"{file} was opened; it should have been refused before opening")

    def fake_open(file: Any, *args: Any, **kwargs: Any) -> Any:
        refuse(file)
        return real_open(file, *args, **kwargs)

    def fake_os_open(path: Any, *args: Any, **kwargs: Any) -> int:
        refuse(path)
        return real_os_open(path, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", fake_open)
    monkeypatch.setattr(io, "open", fake_open)
    monkeypatch.setattr(os, "open", fake_os_open)
    return lambda path: guarded.append(os.path.abspath(path))


# --- FIFOs, symlink loops, long names: refused before opening ------------------------------------------


def test_a_fifo_scenario_is_refused_not_waited_on(tmp_path: Path) -> None:
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-m", "coopnav.cli.main", "sim", str(fifo), "--out", str(tmp_path / "out")]
    # The timeout only stops a hang from stalling the suite; a refusal takes no time at all.
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env, check=False)
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert done.stderr.strip() == (
        f"coopnav sim: error: cannot read {fifo}: it is a FIFO (named pipe), not a regular file; give a regular file"
    )
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("name", "argv"),
    [
        ("log.jsonl", ["inspect", "{fifo}"]),
        ("log.bag", ["inspect", "{fifo}"]),
        ("log.jsonl", ["smooth", "{fifo}", "--out", "{tmp}/out"]),
        ("map.toml", ["inspect", "{tmp}/any.bag", "--topics", "{fifo}"]),
        ("map.toml", ["smooth", "{bag}", "--topics", "{fifo}", "--out", "{tmp}/out"]),
    ],
)
def test_a_fifo_log_or_topic_map_is_refused_before_opening(
    name: str, argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str], no_open_of: Callable[[Path], None]
) -> None:
    fifo = tmp_path / name
    os.mkfifo(fifo)
    no_open_of(fifo)
    line = one_error(capsys, [a.format(fifo=fifo, tmp=tmp_path, bag=SAMPLE_BAG) for a in argv])
    wanted = "a regular file or a directory" if name.endswith(".bag") else "a regular file"
    assert line.endswith(f"{fifo}: it is a FIFO (named pipe), not {wanted}; give {wanted}")
    assert not (tmp_path / "out").exists()


def test_a_fifo_estimator_config_is_refused_before_opening(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_open_of: Callable[[Path], None]
) -> None:
    fifo = tmp_path / "est.toml"
    os.mkfifo(fifo)
    no_open_of(fifo)
    line = one_error(capsys, ["smooth", str(SAMPLE_BAG), "--config", str(fifo), "--out", str(tmp_path / "out")])
    assert f"cannot read estimator config {fifo}: it is a FIFO (named pipe)" in line


def test_a_fifo_inside_a_ros2_bag_directory_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "mission"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    os.mkfifo(bag / "mission.db3")
    line = one_error(capsys, ["inspect", str(bag)])
    assert line.endswith(f"cannot read {bag / 'mission.db3'}: it is a FIFO (named pipe), not a regular file "
                         "or a directory; give a regular file or a directory")  # fmt: skip


def test_an_oversized_ros2_metadata_yaml_is_refused_before_reading(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "mission"
    bag.mkdir()
    with (bag / "metadata.yaml").open("wb") as fh:
        fh.truncate(MAX_METADATA_BYTES + 1)  # sparse
    line = one_error(capsys, ["inspect", str(bag)])
    assert line.endswith(f"cannot read {bag / 'metadata.yaml'}: {MAX_METADATA_BYTES + 1} bytes, more than the "
                         f"{MAX_METADATA_BYTES} accepted; is it the right file?")  # fmt: skip


@pytest.mark.parametrize(
    ("name", "argv", "what"),
    [
        ("log.bag", ["inspect", "{p}"], ""),
        ("log.jsonl", ["inspect", "{p}"], ""),
        ("s.toml", ["sim", "{p}", "--out", "{tmp}/out"], ""),
        ("map.toml", ["inspect", "{tmp}/x.bag", "--topics", "{p}"], "topic map "),
    ],
)
def test_a_symlink_loop_is_named_as_one(
    name: str, argv: list[str], what: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    loop = tmp_path / name
    loop.symlink_to(loop.name)  # a link to itself
    line = one_error(capsys, [a.format(p=loop, tmp=tmp_path) for a in argv])
    assert line.endswith(f"cannot read {what}{loop}: symlink loop (a link that leads back to itself); "
                         "point it at a real file")  # fmt: skip


@pytest.mark.parametrize(
    ("suffix", "command"), [(".bag", "inspect"), (".jsonl", "inspect"), (".jsonl", "smooth"), (".toml", "sim")]
)
def test_a_path_component_longer_than_a_file_name_may_be(
    suffix: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    long = tmp_path / ("a" * 300 + suffix)
    rest = ["--out", str(tmp_path / "out")] if command != "inspect" else []
    line = one_error(capsys, [command, str(long), *rest])
    assert line.endswith(f": a path component is {300 + len(suffix)} characters, more than the 255 "
                         "a file name may have; shorten it")  # fmt: skip


def test_a_fifo_mission_file_named_by_a_scenario_is_refused(tmp_path: Path, no_open_of: Callable[[Path], None]) -> None:
    fifo = tmp_path / "mission.toml"
    os.mkfifo(fifo)
    no_open_of(fifo)
    text = (SCENARIOS_DIR / "thesis-raster.toml").read_text()
    scenario = tmp_path / "s.toml"
    scenario.write_text(text.replace('mission = "thesis-raster"', 'mission = "mission.toml"', 1))
    assert 'mission = "mission.toml"' in scenario.read_text()
    with pytest.raises(ConfigError, match=r"cannot read mission file .*mission\.toml: it is a FIFO \(named pipe\)"):
        load_scenario(scenario)


def test_an_oversized_config_is_refused_before_reading(tmp_path: Path) -> None:
    big = tmp_path / "big.toml"
    with big.open("wb") as fh:
        fh.truncate(MAX_CONFIG_BYTES + 1)  # sparse: no time or disk spent
    with pytest.raises(ConfigError, match=f"^cannot read topic map {big}: {MAX_CONFIG_BYTES + 1} bytes, more than"):
        load_topic_map(big)


@pytest.mark.parametrize("name", ["log.bag", "log.jsonl", "map.toml"])
def test_an_unreadable_input_is_named_so_not_called_damaged(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / name
    shutil.copyfile(SAMPLE_BAG, path)
    real_access = os.access
    # The tests may run as root, whom chmod does not stop: answer for this one file as for anyone else.
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == path else real_access(p, mode, **kw))
    argv = ["inspect", str(SAMPLE_BAG), "--topics", str(path)] if name.endswith(".toml") else ["inspect", str(path)]
    line = one_error(capsys, argv)
    assert line.endswith(f"{path}: permission denied; make it readable (chmod +r) or copy it somewhere readable")


@pytest.mark.parametrize("log", ["loop.jsonl", "loop.bag", "loop.db3"])
def test_smooth_checks_its_inputs_before_comparing_them_with_out(
    log: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    loop = tmp_path / log
    loop.symlink_to(loop.name)
    line = one_error(capsys, ["smooth", str(loop), "--out", str(tmp_path / "out")])
    assert line.endswith(
        f"cannot read {loop}: symlink loop (a link that leads back to itself); point it at a real file"
    )
    long = tmp_path / ("a" * 300 + ".db3")
    assert "a path component is 304 characters" in one_error(
        capsys, ["smooth", str(long), "--out", str(tmp_path / "out")]
    )
    assert not (tmp_path / "out").exists()


# --- BOMs are dropped ------------------------------------------------------------------------------------


def test_a_bom_is_dropped_from_toml(tmp_path: Path) -> None:
    scenario = (SCENARIOS_DIR / "thesis-raster.toml").read_bytes()
    plain, with_bom = tmp_path / "plain.toml", tmp_path / "bom.toml"
    plain.write_bytes(scenario)
    with_bom.write_bytes(BOM + scenario)
    assert load_scenario(with_bom) == load_scenario(plain)
    topics, config = tmp_path / "map.toml", tmp_path / "est.toml"
    topics.write_bytes(BOM + TOPIC_MAP.encode())
    config.write_bytes(BOM + ESTIMATOR_CONFIG.encode())
    assert load_topic_map(topics).vehicles[0].dr == "/lv/odom"
    assert estimator_configs_from_file(config)["fg-batch"].prior.origin_sigma_m == 100.0
    assert with_bom.read_bytes() == BOM + scenario  # the input is not rewritten


def test_a_bom_is_dropped_from_a_jsonl_log(tmp_path: Path) -> None:
    plain = write_jsonl(tmp_path / "plain.jsonl", HEADER, RECORD)
    bommed = write_jsonl(tmp_path / "bom.jsonl", HEADER, RECORD, prefix=BOM)
    before = digest(bommed)
    assert read_mission_log(bommed) == read_mission_log(plain)
    assert read_mission_log(bommed).records == (NavSample(1.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0),)
    assert digest(bommed) == before


def test_jsonl_lines_end_at_newlines_only(tmp_path: Path) -> None:
    # U+2028 and U+0085 are line breaks to str.splitlines, but JSON allows them raw inside a string.
    header = HEADER.replace('"metadata":{}', '"metadata":{"note":"a\u2028b\x85c"}')
    log = read_mission_log(write_jsonl(tmp_path / "log.jsonl", header, RECORD))
    assert log.metadata == {"note": "a\u2028b\x85c"}
    assert len(log.records) == 1


def test_a_jsonl_log_with_crlf_line_ends_reads_as_with_lf(tmp_path: Path) -> None:
    crlf = tmp_path / "crlf.jsonl"
    crlf.write_bytes(f"{HEADER}\r\n{RECORD}\r\n".encode())
    assert read_mission_log(crlf) == read_mission_log(write_jsonl(tmp_path / "lf.jsonl", HEADER, RECORD))


# --- nesting bombs, huge integers, stray bytes ------------------------------------------------------------

ARRAY_BOMB = "a = " + "[" * BOMB_LEVELS + "]" * BOMB_LEVELS + "\n"
DOTTED_BOMB = "a." * BOMB_LEVELS + "a = 1\n"  # tomllib's cost grows with the square of this key's length
TOO_DEEP = f"nested more than {MAX_DEPTH} levels deep"


@pytest.mark.parametrize("bomb", [ARRAY_BOMB, DOTTED_BOMB, "[" + "a." * BOMB_LEVELS + "a]\n"])
def test_toml_nesting_bombs_in_a_scenario_and_a_topic_map(
    bomb: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bomb.toml"
    path.write_text(bomb)
    assert TOO_DEEP in one_error(capsys, ["sim", str(path), "--out", str(tmp_path / "out")])
    assert TOO_DEEP in one_error(capsys, ["inspect", str(SAMPLE_BAG), "--topics", str(path)])
    with pytest.raises(ConfigError, match=f"^estimator config {path}: {TOO_DEEP}"):
        estimator_configs_from_file(path)


def rejected_lines(capsys: pytest.CaptureFixture[str], log: Path) -> str:
    """Inspect a log whose bad lines are rejected, not fatal: exit 0, and the report's line about them."""
    assert main(["inspect", str(log)]) == 0
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return next(line for line in captured.out.splitlines() if line.startswith("rejected "))


def test_json_nesting_bombs_in_a_jsonl_record_and_header(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bomb = '{"x":' * BOMB_LEVELS + "1" + "}" * BOMB_LEVELS
    record = write_jsonl(tmp_path / "record.jsonl", HEADER, RECORD, bomb)
    assert rejected_lines(capsys, record) == (
        f"rejected 1 unreadable lines (1 not_json) at line 3; first: {TOO_DEEP}; no coopnav file nests that deep, "
        "so it is damaged or not meant for coopnav"
    )
    header = write_jsonl(tmp_path / "header.jsonl", HEADER[:-1] + ',"x":' + bomb + "}")
    with pytest.raises(LogFormatError, match=f"^{header}:1: {TOO_DEEP}"):
        read_log(header)


def test_a_nesting_bomb_in_a_bags_metadata(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deep: dict[str, Any] = {}
    for _ in range(2 * MAX_DEPTH):  # deep enough to refuse, shallow enough for json.dumps to write
        deep = {"x": deep}
    bag = tmp_path / "deep.bag"
    with BagWriter(bag, {"deep": deep}) as writer:
        writer.write(NavSample(1.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0))
    line = one_error(capsys, ["inspect", str(bag)])
    assert line.endswith(f"{bag}: /coopnav/metadata: {TOO_DEEP}; no coopnav file nests that deep, "
                         "so it is damaged or not meant for coopnav")  # fmt: skip


def test_a_5000_digit_integer_in_a_jsonl_record(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = write_jsonl(tmp_path / "big.jsonl", HEADER, RECORD, RECORD.replace('"t":1.0', '"t":' + "9" * 5000))
    assert rejected_lines(capsys, log).endswith(
        f"at line 3; first: a number of 5000 digits, more than the {sys.get_int_max_str_digits()} coopnav reads; "
        "it is damaged, or write it as a float"
    )
    alone = write_jsonl(tmp_path / "alone.jsonl", HEADER, RECORD.replace('"t":1.0', '"t":' + "9" * 5000))
    assert "none of its 1 records is usable (1 not_json); first: " in one_error(capsys, ["inspect", str(alone)])


def test_a_5000_digit_integer_in_toml_names_its_line() -> None:
    with pytest.raises(ConfigError, match=r"^m\.toml: a number of 5000 digits \(line 3\)"):
        parse_toml("x = 1\n\ny = " + "7" * 5000 + "\n", "m.toml")


def test_a_byte_that_is_not_utf8_costs_its_jsonl_line_only(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "latin.jsonl"
    log.write_bytes(f"{HEADER}\n{RECORD}\n".encode() + b'{"type":"Nav\xe9Sample"}\n')
    assert rejected_lines(capsys, log) == (
        "rejected 1 unreadable lines (1 not_json) at line 3; first: not UTF-8 text (column 13: byte 0xe9); "
        "the line is corrupt"
    )
    header = tmp_path / "header.jsonl"
    header.write_bytes(HEADER.replace("{}", '{"a":"\xe9"}').encode("latin-1") + b"\n")
    line = one_error(capsys, ["inspect", str(header)])
    assert line.endswith(f"{header}:1: not UTF-8 text (column 61: byte 0xe9); the line is corrupt")


def test_a_byte_that_is_not_utf8_in_toml_names_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "latin.toml"
    path.write_bytes(b'name = "r"\nx = "caf\xe9"\n')
    with pytest.raises(
        ConfigError, match=rf"^{path} is not UTF-8 text \(line 2, column 9: byte 0xe9\); save it as UTF-8$"
    ):
        load_toml(path)


@pytest.mark.parametrize(
    "text",
    [
        'a = "' + "[" * 1000 + '"\n',  # brackets in strings do not nest
        "a = '" + "{" * 1000 + "'\n",
        "# " + "[" * 1000 + "\nb = 1\n",  # nor in comments
        'a = """\n' + "[" * 1000 + '\n"""\n',
        "x = [" + ", ".join(["1.5"] * 1000) + "]\n",  # many floats are many dots, but no long key
        "a = " + "[" * MAX_DEPTH + "]" * MAX_DEPTH + "\n",  # as deep as allowed
    ],
)
def test_legitimate_toml_passes_the_scan(text: str) -> None:
    parse_toml(text, "ok.toml")


def test_legitimate_json_passes_the_scan() -> None:
    assert parse_json('{"a": "' + "[" * 1000 + '"}', "ok:1") == {"a": "[" * 1000}
    assert parse_json("[" * MAX_DEPTH + "]" * MAX_DEPTH, "ok:1") == parse_json("[" * MAX_DEPTH + "]" * MAX_DEPTH, "")
    with pytest.raises(LogFormatError, match=f"^deep:1: {TOO_DEEP}"):
        parse_json("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "deep:1")


# --- --topics on a JSONL log -----------------------------------------------------------------------------


def test_inspect_topics_on_a_jsonl_log_is_checked_then_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = write_jsonl(tmp_path / "log.jsonl", HEADER, RECORD)
    line = one_error(capsys, ["inspect", str(log), "--topics", str(tmp_path / "absent.toml")])
    assert line.startswith(f"coopnav inspect: error: cannot read topic map {tmp_path / 'absent.toml'}:")
    good = tmp_path / "map.toml"
    good.write_text(TOPIC_MAP)
    line = one_error(capsys, ["inspect", str(log), "--topics", str(good)])
    assert line.endswith(f"{log}: a JSONL mission log carries its own record types, so no topic map applies; "
                         "a topic map applies only to bags, so drop it")  # fmt: skip


# --- a ROS1 bag with flipped bytes ------------------------------------------------------------------------


def flipped(tmp_path: Path, seed: int, n_flips: int = 50) -> Path:
    data = bytearray(SAMPLE_BAG.read_bytes())
    rng = random.Random(seed)
    for _ in range(n_flips):
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
    out = tmp_path / f"flipped{seed}.bag"
    out.write_bytes(bytes(data))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2, 5])  # 2 and 5 made rosbags raise a bare AssertionError
def test_a_bag_with_flipped_bytes_is_one_line_in_inspect_and_smooth(
    seed: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = flipped(tmp_path, seed)
    before = digest(bag)
    damaged = f"{bag}: cannot read the bag ("
    # Without --screen inspect reads the index and a few messages: a flip elsewhere is not its to see.
    if main(["inspect", str(bag)]) == 0:
        assert capsys.readouterr().out.splitlines()[-1].startswith("not screened: ")
    else:
        err = capsys.readouterr().err
        assert "Traceback" not in err
        assert damaged in err
    assert damaged in one_error(capsys, ["inspect", str(bag), "--screen"])
    assert damaged in one_error(capsys, ["smooth", str(bag), "--out", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()
    assert digest(bag) == before

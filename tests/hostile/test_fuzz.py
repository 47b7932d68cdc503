"""Fuzzing of the front doors: bags, JSONL logs, TOML files and CLI flags.

Whatever bytes or flags a user gives, coopnav either does its job or raises a
:class:`CoopnavError` whose message is one line; nothing else escapes. The
inputs start from small valid files and are damaged the ways files get damaged
(bytes flipped, cut short, spliced), because random bytes alone rarely get past
a format's first check. Examples are derandomised so every machine runs the
same ones; together these tests take well under the issue's 60 s budget.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coopnav.cli.main import main
from coopnav.errors import CoopnavError
from coopnav.io.bags import BagWriter, load_topic_map
from coopnav.io.bags.survey import survey_bag
from coopnav.io.estimatorfile import estimator_configs_from_file
from coopnav.io.log import read_log
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, StatusReport
from sim.paths import SCENARIOS_DIR
from sim.scenario import load_scenario

#: Examples per front door: enough to reach every layer of a small file, few enough for the budget.
_EXAMPLES = 60
_FUZZ = settings(
    max_examples=_EXAMPLES,
    deadline=None,  # a shared CI machine is slow at times; hangs are caught by the suite's own timeout
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    database=None,
)


def _records() -> list[Message]:
    """A two-vehicle minute: DR and truth at 1 Hz, a status report and a range every 10 s."""
    out: list[Message] = []
    for k in range(60):
        t = float(k)
        for name, east in (("lv", 0.0), ("fv", 20.0)):
            out.append(NavSample(t, name, 1.5 * t, east, 5.0, 0.0, 1.5))
            out.append(GroundTruth(t, name, 1.5 * t, east, 5.0, 0.0))
        if k % 10 == 5:
            out.append(StatusReport(t - 1.0, t, "lv", 1.5 * t, 0.0, 5.0, 0.0, 1.5))
            out.append(RangeMeasurement(t, "fv", "lv", 20.0, 0.5))
    return out


def _write(path: Path) -> Path:
    """Write the records as a log at ``path``; a ROS2 bag becomes the directory ``path`` without its suffix."""
    writer = MissionLogWriter(path, {}) if path.suffix == ".jsonl" else BagWriter(path, {})
    with writer as log:
        for record in _records():
            log.write(record)
    return path if path.exists() else path.with_suffix("")


#: The formats a log comes in: a file each, or a ROS2 bag directory of a storage file and metadata.
_FORMATS = (".bag", ".jsonl", ".mcap", ".db3")


@pytest.fixture(scope="module")
def valid(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, bytes]]:
    """Per format, the files of a small valid log by their path relative to the log."""
    root = tmp_path_factory.mktemp("valid")
    out: dict[str, dict[str, bytes]] = {}
    for suffix in _FORMATS:
        (root / suffix[1:]).mkdir()
        log = _write(root / suffix[1:] / f"mission{suffix}")
        files = sorted(log.iterdir()) if log.is_dir() else [log]
        out[suffix] = {str(f.relative_to(log)) if log.is_dir() else "": f.read_bytes() for f in files}
    return out


@st.composite
def damaged(draw: st.DrawFn, data: bytes) -> bytes:
    """``data`` with a few bytes flipped, a stretch cut out or duplicated, or the end cut off."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "cut", "repeat", "truncate", "insert"]))
        i = draw(st.integers(0, max(len(out) - 1, 0)))
        n = draw(st.integers(1, 64))
        if kind == "flip" and out:
            out[i] ^= draw(st.integers(1, 255))
        elif kind == "cut":
            del out[i : i + n]
        elif kind == "repeat":
            out[i:i] = out[i : i + n]
        elif kind == "truncate":
            del out[i:]
        else:
            out[i:i] = draw(st.binary(min_size=1, max_size=n))
    return bytes(out)


def _one_line(exc: CoopnavError) -> None:
    text = str(exc)
    assert text, "an empty message"
    assert "\n" not in text, f"not a one-line message: {text!r}"


def _refused_or_read(path: Path) -> None:
    try:
        log = read_log(path)
    except CoopnavError as exc:
        _one_line(exc)
        return
    for record in log.records:  # whatever was kept is a valid record
        for field in dataclasses.fields(record):
            value = getattr(record, field.name)
            if isinstance(value, float):
                assert math.isfinite(value), record


@pytest.mark.parametrize("suffix", _FORMATS)
def test_a_damaged_log_is_read_or_refused_in_one_line(
    suffix: str, valid: dict[str, dict[str, bytes]], tmp_path_factory: pytest.TempPathFactory
) -> None:
    files = valid[suffix]

    @_FUZZ
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        root = tmp_path_factory.mktemp("damaged")
        path = root / (f"log{suffix}" if "" in files else "log")
        if "" not in files:
            path.mkdir()
        victim = data.draw(st.sampled_from(sorted(files)))
        for name, content in files.items():
            (path / name if name else path).write_bytes(data.draw(damaged(content)) if name == victim else content)
        _refused_or_read(path)
        if suffix != ".jsonl":  # inspect reads a bag its own way: the same promise holds
            try:
                survey_bag(path)
            except CoopnavError as exc:
                _one_line(exc)

    check()


def _toml_doors() -> list[tuple[str, object]]:
    return [
        ("scenario", load_scenario),
        ("topic map", load_topic_map),
        ("estimator config", estimator_configs_from_file),
    ]


@pytest.mark.parametrize(("door", "load"), _toml_doors(), ids=[d for d, _ in _toml_doors()])
def test_a_damaged_toml_file_is_loaded_or_refused_in_one_line(
    door: str, load: object, tmp_path_factory: pytest.TempPathFactory
) -> None:
    assert callable(load)
    root = tmp_path_factory.mktemp(door.replace(" ", "-"))
    seed = (SCENARIOS_DIR / "thesis-correction.toml").read_bytes()

    @_FUZZ
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        path = root / "input.toml"
        text = data.draw(st.one_of(damaged(seed), st.text(max_size=200).map(str.encode)))
        path.write_bytes(text)
        try:
            load(path)
        except CoopnavError as exc:
            _one_line(exc)

    check()


def test_the_fuzz_seed_scenario_is_valid() -> None:
    """The damaged scenarios start from a file that loads, so the fuzzing reaches past the parser."""
    path = SCENARIOS_DIR / "thesis-correction.toml"
    tomllib.loads(path.read_text())
    load_scenario(path)


#: Values no number flag accepts, each a way users (and scripts) get numbers wrong.
_BAD_NUMBERS = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "1e308", "", " ", "1e", "ten", "0x10", "1_000e400", "10**30"]),
    st.floats(min_value=1e12, allow_nan=False, allow_infinity=True).map(repr),
)
#: Flags that take an amount of zero or more, where negatives are refused too.
_NON_NEGATIVE = st.one_of(_BAD_NUMBERS, st.sampled_from(["-1", "-0.5", "-1e-300"]))
#: Flags that take a positive amount, where zero is refused too.
_POSITIVE = st.one_of(_NON_NEGATIVE, st.just("0"))
#: (command, flag, values it must refuse): the simulator's and the study's number flags.
_NUMBER_FLAGS = [
    (["sim", "thesis-correction"], "--duration", _POSITIVE),
    (["sim", "thesis-correction"], "--seed", _BAD_NUMBERS.filter(lambda v: not v.isdigit())),
    (["study", "single-run"], "--speed", _POSITIVE),
    (["study", "single-run"], "--dr-time", _NON_NEGATIVE),
    (["study", "single-run"], "--transit-time", _NON_NEGATIVE),
    (["study", "single-run"], "--delay", _BAD_NUMBERS),
    (["study", "single-run"], "--p-spurious", _BAD_NUMBERS),
    (["study", "single-run"], "--max-spurious-m", _BAD_NUMBERS),
    (["study", "single-run"], "--iterations", _POSITIVE),
    (["study", "single-run"], "--corrections", _POSITIVE),
    (["study", "single-run"], "--tps", _POSITIVE),
]


@pytest.mark.parametrize(("command", "flag", "values"), _NUMBER_FLAGS, ids=[f"{c[0]}{f}" for c, f, _ in _NUMBER_FLAGS])
def test_a_bad_number_flag_is_one_line_and_non_zero(
    command: list[str],
    flag: str,
    values: st.SearchStrategy[str],
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path_factory.mktemp("out") / "run"
    extra = ["--out", str(out)] if command[0] == "sim" else []

    @settings(_FUZZ, max_examples=_EXAMPLES // 3)
    @given(value=values)
    def check(value: str) -> None:
        argv = [*command, *extra, f"{flag}={value}"]
        code = _exit_code(argv)
        err = capsys.readouterr().err
        assert code != 0, argv
        assert "Traceback" not in err, (argv, err)
        assert len(err.strip().splitlines()) == 1, (argv, err)
        assert not out.exists()

    check()


def _exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        return int(exc.code or 0)

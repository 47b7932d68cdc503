"""Hostile records: every reader checks and counts them alike, and copies of one stamp are never mixed.

Issue 14's measurements: a JSONL log kept a 1e9 m range a bag rejects; one NaN
range refused a whole JSONL log; a DR stream duplicated 50 m north was read as
"nothing sorted, rejected or ignored" and mixed into the estimate.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import pytest
from filetree import digest

from coopnav.cli.main import main
from coopnav.errors import LogFormatError
from coopnav.io.bags import BagWriter
from coopnav.io.log import MissionLog, read_log
from coopnav.io.missionlog import FORMAT, VERSION, record_to_json
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, StatusReport
from sim.cli_run import simulate
from sim.scenario import SCENARIOS_DIR, load_scenario

HEADER = json.dumps({"format": FORMAT, "version": VERSION, "metadata": {}})
SHIFT_M = 50.0  # the hostile copy's offset north


def forged(record: Message, **values: object) -> Message:
    """A record with values its constructor refuses, as a faulty driver would log it."""
    copy = dataclasses.replace(record)
    for name, value in values.items():
        object.__setattr__(copy, name, value)
    return copy


def json_line(record: Message) -> str:
    # json.dumps writes NaN as the NaN token Python's own reader accepts; record_to_json refuses it.
    fields = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
    return json.dumps({"type": type(record).__name__, **fields})


def write_jsonl(path: Path, records: Sequence[Message]) -> Path:
    path.write_text("\n".join([HEADER, *(json_line(r) for r in records)]) + "\n", encoding="utf-8")
    return path


def write_bag(path: Path, records: Sequence[Message]) -> Path:
    with BagWriter(path, {}) as bag:
        for record in records:
            bag.write(record)
    return path


def shifted(sample: NavSample) -> NavSample:
    return dataclasses.replace(sample, north=sample.north + SHIFT_M)


def clean_records(n: int = 10) -> list[Message]:
    """Two vehicles' DR once a second and a range every second second: a log with nothing wrong."""
    out: list[Message] = []
    for k in range(n):
        t = float(k)
        out += [NavSample(t, "lv", t, 0.0, 5.0, 0.0, 1.0), NavSample(t, "fv", t, 100.0, 5.0, 0.0, 1.0)]
        if k % 2:
            out.append(RangeMeasurement(t + 0.5, "fv", "lv", 100.0, 2.0))
    return out


def one_error_line(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"coopnav {command}: error: ")
    return lines[0]


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> MissionLog:
    """A tiny simulated mission (5 min, 8 ranges), read back."""
    root = tmp_path_factory.mktemp("hostile-records")
    scenario = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=300, seed=3)
    simulate(scenario, root / "run", show_progress=False, log_format="jsonl")
    return read_log(root / "run" / "mission.jsonl")


# --- the same checks in a JSONL log as in a bag -----------------------------------------------


def test_a_1e9_m_range_in_jsonl_is_rejected_and_the_rest_smoothed(
    sim_log: MissionLog, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first = sim_log.of_type(RangeMeasurement)[0]
    absurd = dataclasses.replace(first, t=first.t + 0.25, range_m=1e9)
    path = write_jsonl(tmp_path / "absurd.jsonl", [*sim_log.records, absurd])
    before = digest(path)
    log = read_log(path)
    assert log.report.rejected == {"RangeMeasurement": {"absurd": 1}}
    assert absurd not in log.records
    assert len(log.of_type(RangeMeasurement)) == len(sim_log.of_type(RangeMeasurement))
    out = tmp_path / "out"
    assert main(["smooth", str(path), "--estimator", "closed-form", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    n_line = len(sim_log.records) + 2  # the header, then every record, then the forged one
    assert f"coopnav smooth: rejected 1 RangeMeasurement lines (1 absurd) at line {n_line}; first: " in captured.err
    assert "range_m=1000000000.0 m is longer than the 20000 m limit" in captured.err
    summary = json.loads((out / "smooth.json").read_text())
    assert summary["read_report"] == log.report.lines()
    # The forged line changes nothing: the estimator uses what it uses of the clean log.
    clean = tmp_path / "clean"
    assert main(["smooth", str(sim_log.path), "--estimator", "closed-form", "--out", str(clean)]) == 0
    used = json.loads((clean / "smooth.json").read_text())["estimators"][0]["ranges_used"]
    assert used > 0
    assert summary["estimators"][0]["ranges_used"] == used
    assert digest(path) == before


def test_a_jsonl_log_of_absurd_ranges_only_is_one_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_jsonl(tmp_path / "all-bad.jsonl", [RangeMeasurement(1.0, "fv", "lv", 1e9, 2.0)])
    with pytest.raises(LogFormatError, match=r"none of its 1 records is usable \(1 absurd\); first: .*:2: "):
        read_log(path)
    assert main(["smooth", str(path), "--out", str(tmp_path / "out")]) == 1
    assert "none of its 1 records is usable (1 absurd)" in one_error_line(capsys, "smooth")
    assert not (tmp_path / "out").exists()


def test_one_nan_range_is_rejected_and_the_log_still_read(tmp_path: Path) -> None:
    records = clean_records()
    nan = forged(RangeMeasurement(3.25, "fv", "lv", 1.0, 2.0), range_m=math.nan)
    path = write_jsonl(tmp_path / "nan.jsonl", [*records, nan])
    before = digest(path)
    log = read_log(path)
    assert log.report.rejected == {"RangeMeasurement": {"not_finite": 1}}
    assert log.report.at_lines == {"RangeMeasurement": (len(records) + 2,)}
    assert sorted(log.records, key=repr) == sorted(records, key=repr)
    assert digest(path) == before


def test_a_line_that_is_no_record_is_counted_with_its_line_number(tmp_path: Path) -> None:
    path = tmp_path / "junk.jsonl"
    good = [record_to_json(r) for r in clean_records(3)]
    path.write_text("\n".join([HEADER, good[0], "{not json", '{"type": "Sonar"}', *good[1:]]) + "\n")
    log = read_log(path)
    assert log.report.rejected == {"unreadable": {"not_json": 1, "unknown_type": 1}}
    assert log.report.at_lines == {"unreadable": (3, 4)}
    assert len(log.records) == len(good)
    assert log.report.lines()[0].startswith("rejected 2 unreadable lines (1 not_json, 1 unknown_type) at lines 3, 4")


# --- copies of one stamp ------------------------------------------------------------------------


def test_every_dr_sample_copied_50_m_north_in_a_bag_is_refused_naming_the_vehicle(
    sim_log: MissionLog, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    hostile: list[Message] = []
    for record in sim_log.records:
        hostile.append(record)
        if isinstance(record, NavSample) and record.vehicle == "fv":
            hostile.append(shifted(record))
    path = write_bag(tmp_path / "twice.bag", hostile)
    before = digest(path)
    n_fv = sum(isinstance(r, NavSample) and r.vehicle == "fv" for r in sim_log.records)
    expected = (
        f"{n_fv} of the {n_fv} DR stamps of vehicle 'fv' come in copies that disagree (on /coopnav/fv/dr), "
        "so two sources are mixed; map one DR (and truth) topic per vehicle"
    )
    with pytest.raises(LogFormatError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        read_log(path)
    out = tmp_path / "out"
    assert main(["smooth", str(path), "--out", str(out)]) == 1
    assert expected in one_error_line(capsys, "smooth")
    assert not out.exists()
    assert main(["inspect", str(path)]) == 0  # the index alone: the copies are for --screen to find
    assert capsys.readouterr().out.splitlines()[-1].startswith("not screened: ")
    assert main(["inspect", str(path), "--screen"]) == 1
    assert expected in one_error_line(capsys, "inspect")
    assert digest(path) == before
    jsonl = write_jsonl(tmp_path / "twice.jsonl", hostile)
    with pytest.raises(LogFormatError, match=r"vehicle 'fv' come in copies that disagree \(on NavSample\), so two"):
        read_log(jsonl)


def test_a_few_conflicting_stamps_are_rejected_every_copy_never_mixed(tmp_path: Path) -> None:
    records = clean_records()
    bad = [r for r in records if isinstance(r, NavSample) and r.vehicle == "fv" and r.t in (2.0, 5.0)]
    assert len(bad) == 2
    for make, name in ((write_bag, "few.bag"), (write_jsonl, "few.jsonl")):
        log = read_log(make(tmp_path / name, [*records, *(shifted(r) for r in bad)]))
        assert log.report.rejected_by_reason == {"conflicting_stamp": 4}
        fv_times = [r.t for r in log.of_type(NavSample) if r.vehicle == "fv"]
        assert fv_times == [t for t in range(10) if t not in (2, 5)]
        assert all(r.north < SHIFT_M for r in log.of_type(NavSample) if r.vehicle == "fv")
        assert any("conflicting_stamp" in line for line in log.report.lines())


def test_exact_duplicates_are_dropped_and_counted(tmp_path: Path) -> None:
    records = clean_records()
    copies = [r for r in records if isinstance(r, NavSample | RangeMeasurement)][:6]
    assert [type(r).__name__[0] + getattr(r, "vehicle", "") for r in copies] == ["Nlv", "Nfv"] * 2 + ["R", "Nlv"]
    by_source = {
        "dup.bag": {"/coopnav/lv/dr": 3, "/coopnav/fv/dr": 2, "/coopnav/ranges": 1},
        "dup.jsonl": {"NavSample": 5, "RangeMeasurement": 1},
    }
    for make, name in ((write_bag, "dup.bag"), (write_jsonl, "dup.jsonl")):
        log = read_log(make(tmp_path / name, [*records, *copies]))
        assert log.report.rejected_by_reason == {"duplicate": 6}
        assert {s: dict(r) for s, r in log.report.rejected.items()} == {
            s: {"duplicate": n} for s, n in by_source[name].items()
        }
        assert sorted(log.records, key=repr) == sorted(records, key=repr)


def test_an_exact_copy_of_every_sample_is_not_a_second_source(tmp_path: Path) -> None:
    records = clean_records()
    log = read_log(write_bag(tmp_path / "copied.bag", [*records, *records]))
    assert log.report.rejected_by_reason == {"duplicate": len(records)}
    assert sorted(log.records, key=repr) == sorted(records, key=repr)


# --- a bag and a JSONL log of the same bad records report the same ------------------------------


def hostile_records() -> list[Message]:
    ok = RangeMeasurement(1.5, "fv", "lv", 100.0, 2.0)
    status = StatusReport(2.0, 2.5, "lv", 1.0, 2.0, 5.0, 0.0, 1.0)
    truth = GroundTruth(4.0, "lv", 4.0, 0.0, 5.0, 0.0)
    return [
        *clean_records(),
        forged(ok, t=3.5, range_m=math.nan),
        forged(ok, t=4.5, range_m=-1.0),
        dataclasses.replace(ok, t=5.5, range_m=1e9),
        forged(ok, t=6.5, dst="fv"),
        status,
        dataclasses.replace(status, north=-7.0),  # the same stamp, another position
        dataclasses.replace(ok, t=7.75),
        dataclasses.replace(ok, t=7.75, range_m=140.0),  # the same pair and stamp, another range
        truth,
        truth,
    ]


def test_a_bag_and_a_jsonl_log_of_the_same_bad_records_report_the_same(tmp_path: Path) -> None:
    bag = read_log(write_bag(tmp_path / "bad.mcap", hostile_records()))
    jsonl = read_log(write_jsonl(tmp_path / "bad.jsonl", hostile_records()))
    expected = {"absurd": 1, "conflicting_stamp": 4, "duplicate": 1, "negative": 1, "not_finite": 1, "self_range": 1}
    assert bag.report.rejected_by_reason == expected
    assert jsonl.report.rejected_by_reason == expected
    assert sorted(bag.records, key=repr) == sorted(jsonl.records, key=repr)
    assert len(bag.of_type(GroundTruth)) == 1
    assert not bag.of_type(StatusReport)


def test_inspect_prints_what_the_jsonl_reader_rejected(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_jsonl(tmp_path / "bad.jsonl", hostile_records())
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    ranges = "rejected 6 RangeMeasurement lines (1 absurd, 2 conflicting_stamp, 1 negative, 1 not_finite, 1 self"
    assert any(line.startswith(ranges) for line in out)
    assert any(line.startswith("rejected 2 StatusReport lines (2 conflicting_stamp)") for line in out)
    clean = write_jsonl(tmp_path / "clean.jsonl", clean_records())
    assert main(["inspect", str(clean)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "nothing sorted or rejected"

"""coopnav.io.missionlog: JSON Lines mission logs, written atomically and read back validated."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.errors import LogFormatError
from coopnav.io.missionlog import (
    FORMAT,
    RECORD_TYPES,
    VERSION,
    JsonlLog,
    iter_lines,
    read_mission_log,
    record_from_json,
    record_to_json,
)
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import (
    CommsEvent,
    GroundTruth,
    Message,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
    StatusRequest,
    WaypointCommand,
)

RECORDS: list[Message] = [
    NavSample(0.0, "lv", 1.5, -2.25, 5.0, 0.1 + 0.2, 1.5),
    GroundTruth(0.0, "lv", 1.0, -2.0, 5.0, -3.0),
    NavSample(0.1, "fv", -20.0, 0.0, 10.0, 3.141592653589793, 0.0),
    RangeMeasurement(0.65, "fv", "lv", 20.000000000000004, 0.1),
    StatusReport(1.0, 3.2, "lv", 10.0, 1e-300, 5.0, -0.5, 1.5, (200.0, -40.0), None),
    StatusReport(4.0, 4.0, "lv", 10.0, 0.0, 5.0, 0.5, 0.0),
    StatusRequest(1.0, 3.2, "fv", "lv"),
    WaypointCommand(2.0, "lv", 200.0, 0.0, 1.5, "transit"),
    WaypointCommand(2.5, "fv", -20.0, 10.0, 1.0),
    CommsEvent(3.2, "delivered", "status", "lv", "fv", "range 300.0 m — ünïcødé"),
    CommsEvent(3.3, "dead_zone_opened", "status", "lv", "lv"),
    RelativeEstimate(5.0, 1.25, -0.75, (2.0, 0.5, 0.5, 1.0)),
]
METADATA: dict[str, Any] = {"scenario": "thesis-raster", "seed": 1, "vehicles": ["lv", "fv"], "nested": {"a": [1.5]}}
HEADER = json.dumps({"format": FORMAT, "version": VERSION, "metadata": {}})


def names(directory: Path) -> list[str]:
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*"))


def write_log(path: Path, records: list[Message] = RECORDS, metadata: dict[str, Any] = METADATA) -> None:
    with MissionLogWriter(path, metadata) as writer:
        for record in records:
            writer.write(record)


def write_then_fail(path: Path, records: list[Message], error: Exception) -> None:
    with MissionLogWriter(path, METADATA) as writer:
        for record in records:
            writer.write(record)
        assert writer.count == len(records)
        raise error


def log_with(tmp_path: Path, *lines: str, header: str = HEADER) -> Path:
    path = tmp_path / "m.jsonl"
    path.write_text("\n".join([header, *lines]) + "\n", encoding="utf-8")
    return path


def refused(path: Path) -> str:
    with pytest.raises(LogFormatError) as info:
        read_mission_log(path)
    return str(info.value)


def range_line(**changes: Any) -> str:
    obj: dict[str, Any] = {"type": "RangeMeasurement", "t": 1.0, "src": "fv", "dst": "lv", "range_m": 5.0}
    obj["sigma_m"] = 1.0
    obj.update(changes)
    return json.dumps({k: v for k, v in obj.items() if v is not ...})


# --- writing and reading back -----------------------------------------------------------------


def test_the_sample_covers_every_record_type() -> None:
    assert {type(r).__name__ for r in RECORDS} == set(RECORD_TYPES)
    assert all(RECORD_TYPES[type(r).__name__] is type(r) for r in RECORDS)


def test_records_of_every_type_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    write_log(path)
    log = read_mission_log(path)
    assert isinstance(log, JsonlLog)
    assert log.records == tuple(RECORDS)
    assert [type(r) for r in log.records] == [type(r) for r in RECORDS]
    assert log.metadata == METADATA
    report = log.records[4]
    assert isinstance(report, StatusReport)
    assert report.current_wp == (200.0, -40.0)
    assert isinstance(report.current_wp, tuple)
    estimate = log.records[-1]
    assert isinstance(estimate, RelativeEstimate)
    assert isinstance(estimate.covariance, tuple)
    assert names(tmp_path) == ["log.jsonl"]


def test_the_file_layout_is_a_header_then_one_record_per_line(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    write_log(path)
    raw = path.read_bytes()
    assert raw.endswith(b"\n")
    assert b"\r" not in raw
    lines = raw.decode("utf-8").split("\n")[:-1]
    assert len(lines) == 1 + len(RECORDS)
    assert json.loads(lines[0]) == {"format": "coopnav-missionlog", "version": 1, "metadata": METADATA}
    assert lines[1:] == [record_to_json(r) for r in RECORDS]
    assert json.loads(lines[4])["type"] == "RangeMeasurement"
    assert list(iter_lines(read_mission_log(path))) == lines[1:]


def test_metadata_added_after_the_records_reaches_the_header(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    with MissionLogWriter(path, {"scenario": "x"}) as writer:
        assert writer.metadata == {"scenario": "x"}
        for record in RECORDS:
            writer.write(record)
        writer.metadata["dr_error_percent_dt"] = {"lv": 2.6, "fv": 2.8}
        writer.metadata["scenario"] = "y"
        assert writer.count == len(RECORDS)
    log = read_mission_log(path)
    assert log.metadata == {"scenario": "y", "dr_error_percent_dt": {"lv": 2.6, "fv": 2.8}}
    assert log.records == tuple(RECORDS)


def test_writing_the_same_records_twice_gives_byte_identical_files(tmp_path: Path) -> None:
    write_log(tmp_path / "a.jsonl")
    write_log(tmp_path / "b.jsonl")
    assert (tmp_path / "a.jsonl").read_bytes() == (tmp_path / "b.jsonl").read_bytes()
    before = (tmp_path / "a.jsonl").read_bytes()
    write_log(tmp_path / "a.jsonl")  # over an existing log
    assert (tmp_path / "a.jsonl").read_bytes() == before
    assert names(tmp_path) == ["a.jsonl", "b.jsonl"]


def test_a_log_without_records_reads_back_empty(tmp_path: Path) -> None:
    path = tmp_path / "empty.jsonl"
    write_log(path, records=[], metadata={})
    log = read_mission_log(path)
    assert log == JsonlLog({}, ())
    assert log.of_type(NavSample) == []


def test_the_destination_directory_is_created(tmp_path: Path) -> None:
    path = tmp_path / "runs" / "one" / "log.jsonl"
    write_log(path, records=RECORDS[:2])
    assert read_mission_log(path).records == tuple(RECORDS[:2])


def test_if_the_block_raises_no_file_is_left(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    with pytest.raises(RuntimeError, match="boom"):
        write_then_fail(path, RECORDS, RuntimeError("boom"))
    assert not path.exists()
    assert names(tmp_path) == []


def test_if_the_block_raises_an_existing_log_is_untouched(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    write_log(path, records=RECORDS[:3])
    before = path.read_bytes()
    with pytest.raises(KeyError):
        write_then_fail(path, RECORDS[5:6], KeyError("x"))
    assert path.read_bytes() == before
    assert names(tmp_path) == ["log.jsonl"]


def test_of_type_filters_in_file_order(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    write_log(path)
    log = read_mission_log(path)
    assert log.of_type(NavSample) == [RECORDS[0], RECORDS[2]]
    assert log.of_type(StatusReport) == [RECORDS[4], RECORDS[5]]
    assert log.of_type(RangeMeasurement) == [RECORDS[3]]
    assert log.of_type(CommsEvent) == [RECORDS[9], RECORDS[10]]
    assert sum(len(log.of_type(cls)) for cls in RECORD_TYPES.values()) == len(RECORDS)
    assert log.of_type(int) == []


@pytest.mark.parametrize("record", RECORDS, ids=lambda r: type(r).__name__)
def test_record_json_round_trip(record: Message) -> None:
    line = record_to_json(record)
    assert "\n" not in line
    assert json.loads(line)["type"] == type(record).__name__
    again = record_from_json(line, "x:2")
    assert again == record
    assert record_to_json(again) == line


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(deadline=None, derandomize=True, database=None)  # the same examples on every machine
@given(t=finite, north=finite, east=finite, heading=finite, speed=st.floats(0.0, 1e300))
def test_floats_survive_the_round_trip_exactly(
    t: float, north: float, east: float, heading: float, speed: float
) -> None:
    record = NavSample(t, "lv", north, east, 5.0, heading, speed)
    again = record_from_json(record_to_json(record), "x:2")
    assert again == record
    assert isinstance(again, NavSample)
    assert [again.t, again.north, again.east, again.heading, again.speed] == [t, north, east, heading, speed]


# --- reading refuses bad files, and rejects and counts bad records ---------------------------


def test_a_file_without_the_header_is_refused_naming_line_1(tmp_path: Path) -> None:
    path = tmp_path / "m.jsonl"
    path.write_text(record_to_json(RECORDS[0]) + "\n", encoding="utf-8")
    assert refused(path) == f"{path}:1: not a coopnav mission log (no 'coopnav-missionlog' header)"


@pytest.mark.parametrize("first", ["not json", "[1, 2]", '{"format": "other-log", "version": 1}', '{"version": 1}', ""])
def test_a_bad_first_line_is_not_a_mission_log(tmp_path: Path, first: str) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), header=first)
    assert f"{path}:1: not a coopnav mission log" in refused(path)


@pytest.mark.parametrize(("version", "shown"), [(2, "2"), (0, "0"), ("1", "'1'"), (None, "None")])
def test_a_wrong_version_is_refused(tmp_path: Path, version: object, shown: str) -> None:
    header = json.dumps({"format": FORMAT, "version": version, "metadata": {}})
    path = log_with(tmp_path, header=header)
    assert refused(path) == f"{path}:1: mission log version {shown}; this coopnav reads 1"


def test_an_empty_or_missing_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.jsonl"
    path.write_text("", encoding="utf-8")
    assert "empty file" in refused(path)
    assert refused(tmp_path / "absent.jsonl").startswith(f"cannot read {tmp_path / 'absent.jsonl'}")


def rejected_once(path: Path, source: str, reason: str, line: int) -> str:
    """Read a log with one bad line among good ones: the line is rejected and counted, not fatal."""
    log = read_mission_log(path)
    assert log.report.rejected == {source: {reason: 1}}
    assert log.report.at_lines == {source: (line,)}
    return log.report.first_rejection[source]


def test_an_unknown_record_type_is_rejected_naming_the_line(tmp_path: Path) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), '{"type": "Sonar", "t": 1.0}')
    message = rejected_once(path, "unreadable", "unknown_type", 3)
    assert message.startswith("unknown record type 'Sonar'")
    assert str(sorted(RECORD_TYPES)) in message
    assert read_mission_log(path).records == (RECORDS[0],)


def test_blank_lines_are_skipped_but_still_counted(tmp_path: Path) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), "", "   ", '{"type": "Sonar"}')
    assert rejected_once(path, "unreadable", "unknown_type", 5).startswith("unknown record type")
    ok = log_with(tmp_path, "", record_to_json(RECORDS[0]), "")
    assert read_mission_log(ok).records == (RECORDS[0],)


def test_a_record_without_a_type_is_rejected(tmp_path: Path) -> None:
    for line in ('{"t": 1.0}', "[1, 2]"):
        path = log_with(tmp_path, record_to_json(RECORDS[0]), line)
        assert rejected_once(path, "unreadable", "not_a_record", 3) == "a record must be a JSON object with a 'type'"


def test_a_log_with_no_usable_record_is_refused_naming_the_first(tmp_path: Path) -> None:
    path = log_with(tmp_path, '{"t": 1.0}', range_line(range_m=-1.0))
    assert refused(path) == (
        f"{path}: none of its 2 records is usable (1 negative, 1 not_a_record); "
        f"first: {path}:2: a record must be a JSON object with a 'type'"
    )


def test_a_record_with_a_missing_field_is_rejected(tmp_path: Path) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), range_line(sigma_m=...))
    assert rejected_once(path, "RangeMeasurement", "malformed", 3) == "RangeMeasurement: missing key 'sigma_m'"


def test_a_record_with_an_extra_field_is_rejected(tmp_path: Path) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), range_line(snr_db=12.0))
    allowed = "dst, range_m, sigma_m, src, t"
    message = rejected_once(path, "RangeMeasurement", "malformed", 3)
    assert message == f"RangeMeasurement: unknown key 'snr_db'; allowed keys: {allowed}"


def test_a_field_with_a_default_may_be_left_out(tmp_path: Path) -> None:
    line = '{"type":"WaypointCommand","t":1.0,"vehicle":"lv","north":1.0,"east":2.0,"speed":1.5}'
    assert read_mission_log(log_with(tmp_path, line)).records == (WaypointCommand(1.0, "lv", 1.0, 2.0, 1.5, ""),)


@pytest.mark.parametrize(
    ("line", "source", "reason", "expected"),
    [
        (range_line(range_m=-1.0), "RangeMeasurement", "negative", "RangeMeasurement: range_m=-1.0 is negative"),
        (range_line(sigma_m=0.0), "RangeMeasurement", "invalid", "RangeMeasurement.sigma_m=0.0 must be > 0"),
        (range_line(dst="fv"), "RangeMeasurement", "self_range", "RangeMeasurement: a range from 'fv' to itself"),
        (range_line(src=""), "RangeMeasurement", "invalid", "RangeMeasurement.src is empty"),
        (range_line(t=float("nan")), "RangeMeasurement", "invalid", "RangeMeasurement.t=nan is not finite"),
        (range_line(range_m=float("inf")), "RangeMeasurement", "not_finite", "RangeMeasurement: range_m=inf is not"),
        (range_line(range_m=1e9), "RangeMeasurement", "absurd", "range_m=1000000000.0 m is longer than the 20000 m"),
        (range_line(t="1.0"), "RangeMeasurement", "malformed", "RangeMeasurement.t='1.0' must be a number"),
        (range_line(t=-1.0), "RangeMeasurement", "bad_stamp", "RangeMeasurement.t=-1.0 s is outside [0, 2147483648)"),
        (
            '{"type":"StatusRequest","t_sent":5.0,"t_received":4.0,"src":"fv","dst":"lv"}',
            "StatusRequest",
            "invalid",
            "StatusRequest received at t=4.0 before it was sent at t=5.0",
        ),
        (
            '{"type":"RelativeEstimate","t":1.0,"offset_north":0.0,"offset_east":0.0,"covariance":[1.0,2.0,3.0,1.0]}',
            "RelativeEstimate",
            "invalid",
            "is not symmetric positive semi-definite",
        ),
    ],
)
def test_an_invalid_value_is_rejected_naming_the_line(
    tmp_path: Path, line: str, source: str, reason: str, expected: str
) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), record_to_json(RECORDS[1]), line)
    assert expected in rejected_once(path, source, reason, 4)
    assert read_mission_log(path).records == tuple(RECORDS[:2])


@pytest.mark.parametrize(
    ("line", "source"),
    [
        # a waypoint that is not a (north, east) pair
        (
            '{"type":"StatusReport","t_sent":1.0,"t_received":2.0,"vehicle":"lv","north":1.0,"east":2.0,'
            '"depth":3.0,"course":0.0,"speed":1.0,"current_wp":[1.0],"next_wp":null}',
            "StatusReport",
        ),
        # a covariance that is not 2x2
        (
            '{"type":"RelativeEstimate","t":1.0,"offset_north":0.0,"offset_east":0.0,"covariance":[1.0,0.0,0.0]}',
            "RelativeEstimate",
        ),
        # a vehicle name that is not a string
        (range_line(src=5), "RangeMeasurement"),
    ],
    ids=["short-waypoint", "short-covariance", "numeric-name"],
)
def test_a_malformed_record_is_rejected_and_counted(tmp_path: Path, line: str, source: str) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), line)
    assert rejected_once(path, source, "malformed", 3)


def test_a_record_type_that_is_not_a_name_is_unreadable(tmp_path: Path) -> None:
    path = log_with(tmp_path, record_to_json(RECORDS[0]), '{"type":["NavSample"],"t":1.0}')
    assert rejected_once(path, "unreadable", "unknown_type", 3).startswith("unknown record type ['NavSample']")


@pytest.mark.parametrize("metadata", ["null", "[1, 2]", '"text"'])
def test_a_header_whose_metadata_is_not_an_object_is_a_log_format_error(tmp_path: Path, metadata: str) -> None:
    header = f'{{"format": "{FORMAT}", "version": 1, "metadata": {metadata}}}'
    path = log_with(tmp_path, header=header)
    with pytest.raises(LogFormatError, match="^" + re.escape(f"{path}:1: ")):
        read_mission_log(path)


def test_a_truncated_log_keeps_every_complete_record(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    write_log(path)
    text = path.read_text(encoding="utf-8")
    path.write_text(text[: len(text) - 15], encoding="utf-8")  # cut inside the last record
    message = rejected_once(path, "unreadable", "not_json", 1 + len(RECORDS))
    assert message.startswith("not JSON (")
    assert message.endswith("the log is corrupt or truncated")
    assert read_mission_log(path).records == tuple(RECORDS[:-1])


def test_record_from_json_names_where() -> None:
    with pytest.raises(LogFormatError, match=r"^run\.jsonl:7: not JSON"):
        record_from_json('{"type": "NavSample", ', "run.jsonl:7")

"""coopnav.io.bags: every record type through a bag and back, in ROS1, ROS2 sqlite3 and MCAP; atomic writes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from coopnav.errors import LogFormatError, OutputError
from coopnav.io.bags import BagWriter, read_bag
from coopnav.io.bags.stamps import from_ns, to_ns
from coopnav.io.log import read_log
from coopnav.io.missionlog import RECORD_TYPES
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

# Time order (by t, or t_received for reports and requests), ties included, times whole nanoseconds.
RECORDS: list[Message] = [
    NavSample(0.0, "lv", 1.5, -2.25, 5.0, 0.1 + 0.2, 1.5),
    GroundTruth(0.0, "lv", 1.0, -2.0, 5.0, -3.0),
    NavSample(0.0, "fv", -20.0, 0.0, 10.0, -math.pi, 0.0),
    GroundTruth(0.0, "fv", -21.0, 0.5, 10.0, 3.0),
    RangeMeasurement(0.65, "fv", "lv", 20.000000000000004, 0.1),
    RangeMeasurement(0.65, "lv", "fv", 1234.567, 0.1),
    RangeMeasurement(0.7, "fv", "beacon 1", 5000.0, 2.0),
    WaypointCommand(2.0, "lv", 200.0, 0.0, 1.5, "transit"),
    WaypointCommand(2.5, "fv", -20.0, 10.0, 1.0),
    StatusReport(1.0, 3.2, "lv", 10.0, 1e-300, 5.0, -0.5, 1.5, (200.0, -40.0), None),
    StatusRequest(1.0, 3.2, "fv", "lv"),
    CommsEvent(3.2, "delivered", "status", "lv", "fv", "range 300.0 m — ünïcødé"),
    CommsEvent(3.3, "dead_zone_opened", "status", "lv", "lv"),
    StatusReport(4.0, 4.0, "lv", 10.0, 0.0, 5.0, 0.5, 0.0, None, (1.0, 2.0)),
    RelativeEstimate(5.0, 1.25, -0.75, (2.0, 0.5, 0.5, 1.0)),
    NavSample(1722000000.5, "lv", 3.0, 4.0, 5.0, 2.0, 1.0),
]
METADATA: dict[str, Any] = {"scenario": {"name": "x", "tuple": [1.5, 2]}, "seed": 1, "text": "ünïcødé"}
FORMATS = ["bag", "db3", "mcap"]
# Headings go through a quaternion: back within a few ulps of pi (measured: 2.5 at worst over 1e5 headings).
HEADING_TOL = 4 * math.ulp(math.pi)
# AcousticRange.range_m is float32: a range comes back within half a float32 ulp, a relative 2**-24.
RANGE_REL_TOL = 2.0**-24


def names(directory: Path) -> list[str]:
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*"))


def write(
    path: Path, records: list[Message] = RECORDS, metadata: dict[str, Any] = METADATA, then: Any = None
) -> BagWriter:
    with BagWriter(path, metadata) as writer:
        for record in records:
            writer.write(record)
        if then is not None:
            then()
    return writer


def boom() -> None:
    raise RuntimeError("boom")


def assert_same(got: Message, want: Message) -> None:
    """Equal, except the two documented losses: heading to a few ulps (wrapped) and float32 ranges."""
    assert type(got) is type(want)
    if isinstance(want, NavSample | GroundTruth):
        assert isinstance(got, NavSample | GroundTruth)
        assert abs(math.remainder(got.heading - want.heading, 2 * math.pi)) <= HEADING_TOL
        assert -math.pi <= got.heading < math.pi
        assert got == type(want)(**{**_fields(want), "heading": got.heading})
    elif isinstance(want, RangeMeasurement):
        assert isinstance(got, RangeMeasurement)
        assert got.range_m == pytest.approx(want.range_m, rel=RANGE_REL_TOL, abs=0.0)
        assert got.range_m == float(np.float32(want.range_m))
        assert got == RangeMeasurement(want.t, want.src, want.dst, got.range_m, want.sigma_m)
    else:
        assert got == want


def _fields(record: Any) -> dict[str, Any]:
    return {name: getattr(record, name) for name in record.__dataclass_fields__}


def test_the_sample_covers_every_record_type() -> None:
    assert {type(r).__name__ for r in RECORDS} == set(RECORD_TYPES)


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_record_type_round_trips(tmp_path: Path, fmt: str) -> None:
    writer = write(tmp_path / f"mission.{fmt}")
    assert writer.count == len(RECORDS)
    log = read_bag(tmp_path / f"mission.{fmt}")
    assert len(log.records) == len(RECORDS)
    for got, want in zip(log.records, RECORDS, strict=True):
        assert_same(got, want)
    assert log.metadata == METADATA
    assert log.report.n_rejected == 0
    assert log.report.n_out_of_order == 0
    assert log.report.unknown_topics == {}
    assert log.report.frames == {"/coopnav/lv/dr": "ned", "/coopnav/lv/truth": "ned", "/coopnav/fv/dr": "ned"} | {
        "/coopnav/fv/truth": "ned"
    }
    assert log.topic_map == writer.topic_map()
    exact = [r for r in RECORDS if not isinstance(r, NavSample | GroundTruth | RangeMeasurement)]
    assert [r for r in log.records if type(r) in {type(e) for e in exact}] == exact
    assert log.of_type(StatusReport)[0].current_wp == (200.0, -40.0)
    assert log.of_type(StatusReport)[1].current_wp is None
    assert log.of_type(StatusReport)[1].next_wp == (1.0, 2.0)


def test_records_in_the_same_nanosecond_keep_their_order_in_every_format(tmp_path: Path) -> None:
    # rosbag1 indexes per connection; Header.seq restores the write order across topics.
    rng = np.random.default_rng(7)
    records: list[Message] = []
    # Each (type, vehicle) once per stamp: copies of one stamp that disagree are rejected (coopnav.io.duplicates).
    combos = [(kind, vehicle) for kind in range(3) for vehicle in ("lv", "fv", "c")]
    group = rng.permutation(len(combos))
    for k in range(60):
        t = float(k // 6)
        if k % 6 == 0:
            group = rng.permutation(len(combos))
        kind, vehicle = combos[int(group[k % 6])]
        if kind == 0:
            records.append(NavSample(t, vehicle, float(k), 0.0, 1.0, 0.5, 1.0))
        elif kind == 1:
            records.append(GroundTruth(t, vehicle, float(k), 1.0, 1.0, 0.5))
        else:
            records.append(WaypointCommand(t, vehicle, float(k), 2.0, 1.0, "x"))
    for fmt in FORMATS:
        write(tmp_path / f"m_{fmt}.{fmt}", records)
        got = read_bag(tmp_path / f"m_{fmt}.{fmt}").records
        assert [(type(r).__name__, r.vehicle, r.north) for r in got] == [  # type: ignore[union-attr]
            (type(r).__name__, r.vehicle, r.north)  # type: ignore[union-attr]
            for r in records
        ]


@pytest.mark.parametrize("fmt", FORMATS)
def test_read_log_takes_any_bag_and_the_jsonl_log(tmp_path: Path, fmt: str) -> None:
    write(tmp_path / f"mission.{fmt}")
    via_log = read_log(tmp_path / f"mission.{fmt}")
    assert via_log.records == read_bag(tmp_path / f"mission.{fmt}").records


def test_ros2_bags_are_directories_named_by_the_storage_file(tmp_path: Path) -> None:
    db3, mcap = write(tmp_path / "out" / "a.db3"), write(tmp_path / "out" / "b.mcap")
    assert db3.bag_path == tmp_path / "out" / "a"
    assert mcap.bag_path == tmp_path / "out" / "b"
    assert (db3.format, mcap.format) == ("sqlite3", "mcap")
    assert names(tmp_path / "out") == ["a", "a/a.db3", "a/metadata.yaml", "b", "b/b.mcap", "b/metadata.yaml"]
    # The writer's name, the directory and the storage file inside it all read the same bag.
    for path in (tmp_path / "out" / "a.db3", tmp_path / "out" / "a", tmp_path / "out" / "a" / "a.db3"):
        assert len(read_bag(path).records) == len(RECORDS)
    assert write(tmp_path / "c.bag").bag_path == tmp_path / "c.bag"
    assert (tmp_path / "c.bag").is_file()


def test_metadata_added_before_the_end_is_stored(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "m.bag", {"a": 1}) as writer:
        writer.write(RECORDS[0])
        writer.metadata["vehicles"] = {"lv": {"dr_error_m": 2.5}}
    assert read_bag(tmp_path / "m.bag").metadata == {"a": 1, "vehicles": {"lv": {"dr_error_m": 2.5}}}


def test_an_empty_bag_reads_back_empty(tmp_path: Path) -> None:
    write(tmp_path / "e.mcap", [], {})
    log = read_bag(tmp_path / "e.mcap")
    assert log.records == ()
    assert log.metadata == {}


def test_ranges_with_different_noise_go_to_separate_topics(tmp_path: Path) -> None:
    records: list[Message] = [
        RangeMeasurement(1.0, "fv", "lv", 100.0, 1.0),
        RangeMeasurement(2.0, "fv", "lv", 101.0, 3.0),
        RangeMeasurement(3.0, "lv", "fv", 102.0, 1.0),
    ]
    writer = write(tmp_path / "r.bag", records)
    assert [(r.topic, r.sigma_m, r.modems) for r in writer.topic_map().ranges] == [
        ("/coopnav/ranges", 1.0, ((1, "fv"), (2, "lv"))),
        ("/coopnav/ranges_2", 3.0, ((1, "fv"), (2, "lv"))),
    ]
    assert read_bag(tmp_path / "r.bag").records == tuple(records)


def test_vehicle_names_that_are_not_ros_names_get_safe_topics(tmp_path: Path) -> None:
    records: list[Message] = [NavSample(0.0, "auv-1", 0.0, 0.0, 0.0, 0.0, 0.0), NavSample(0.0, "auv_1", 1, 1, 1, 0, 0)]
    records.append(GroundTruth(0.0, "2nd", 0.0, 0.0, 0.0, 0.0))
    writer = write(tmp_path / "n.db3", records)
    assert [(v.name, v.dr, v.truth) for v in writer.topic_map().vehicles] == [
        ("auv-1", "/coopnav/auv_1/dr", None),
        ("auv_1", "/coopnav/auv_1_2/dr", None),
        ("2nd", None, "/coopnav/v2nd/truth"),
    ]
    assert [r.vehicle for r in read_bag(tmp_path / "n.db3").records] == ["auv-1", "auv_1", "2nd"]  # type: ignore[union-attr]


# --- times -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("t", "ns"), [(0.0, 0), (0.65, 650_000_000), (3.2, 3_200_000_000), (1722000000.5, 1_722_000_000_500_000_000)]
)
def test_whole_nanosecond_times_survive_exactly(t: float, ns: int) -> None:
    assert to_ns(t) == ns
    assert from_ns(ns) == t


def test_other_times_move_by_less_than_half_a_nanosecond() -> None:
    rng = np.random.default_rng(3)
    for t in rng.uniform(0.0, 1e5, 1000):
        assert abs(from_ns(to_ns(float(t))) - float(t)) <= 0.5e-9 + math.ulp(float(t))
    assert from_ns(to_ns(0.1 + 0.2)) == 0.3


@pytest.mark.parametrize("t", [-1.0, -1e-12, 2.0**31, 1e300])
def test_a_time_no_bag_can_hold_is_refused_and_nothing_is_left(tmp_path: Path, t: float) -> None:
    with pytest.raises(OutputError, match=r"cannot be stored in a ROS bag: times must be in \[0, 2147483648\) s"):
        write(tmp_path / "t.bag", [RECORDS[0], CommsEvent(t, "sent", "status", "lv", "fv")])
    assert names(tmp_path) == []


# --- atomic, never overwriting ------------------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_existing_log_is_never_overwritten(tmp_path: Path, fmt: str) -> None:
    write(tmp_path / f"m.{fmt}")
    before = {name: p.read_bytes() for name in names(tmp_path) if (p := tmp_path / name).is_file()}
    with pytest.raises(OutputError, match="exists; coopnav never overwrites a log: remove it or pick another name"):
        BagWriter(tmp_path / f"m.{fmt}", {})
    assert {name: (tmp_path / name).read_bytes() for name in before} == before
    assert names(tmp_path) == sorted([*before, *([] if fmt == "bag" else ["m"])])


@pytest.mark.parametrize("fmt", FORMATS)
def test_if_the_block_raises_nothing_is_left(tmp_path: Path, fmt: str) -> None:
    with pytest.raises(RuntimeError, match="boom"):
        write(tmp_path / "sub" / f"m.{fmt}", then=boom)
    assert names(tmp_path) == ["sub"]


def test_metadata_that_is_not_json_is_refused_and_nothing_is_left(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="the metadata is not JSON"):
        write(tmp_path / "m.mcap", RECORDS[:2], {"bad": float("nan")})
    assert names(tmp_path) == []


def test_a_destination_that_appears_while_writing_is_not_overwritten(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="appeared while it was being written; nothing was overwritten"):
        write(tmp_path / "m.bag", RECORDS[:1], then=lambda: (tmp_path / "m.bag").write_text("someone else's"))
    assert (tmp_path / "m.bag").read_text() == "someone else's"
    assert names(tmp_path) == ["m.bag"]


@pytest.mark.parametrize("name", ["m.jsonl", "m", "m.txt"])
def test_a_name_without_a_bag_suffix_is_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputError, match=r"use a \.bag, \.db3 or \.mcap name"):
        BagWriter(tmp_path / name, {})
    assert names(tmp_path) == []


def test_an_unwritable_directory_is_an_output_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="cannot write"):
        BagWriter(tmp_path / "file" / "m.bag", {})


def test_reading_a_missing_bag_is_a_log_format_error(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match=r"cannot read .*absent\.bag: no such file"):
        read_bag(tmp_path / "absent.bag")
    with pytest.raises(LogFormatError, match=r"no such bag \(neither the file nor the directory"):
        read_log(tmp_path / "absent.mcap")
    with pytest.raises(LogFormatError, match="not a log coopnav reads"):
        read_log(tmp_path / "absent.csv")

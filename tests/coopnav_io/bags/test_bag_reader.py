"""coopnav.io.bags.reader: foreign bags, NED from ENU, repairs and rejections counted, clear errors."""

from __future__ import annotations

import json
import math
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import NS, T0, ForeignBag
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2

from coopnav.errors import LogFormatError
from coopnav.io.bags import BagError, BagWriter, TopicMap, VehicleTopics, load_topic_map, read_bag
from coopnav.io.bags.msgdefs import STATUS_REQUEST, typestore
from coopnav.io.log import read_log, record_time
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement, StatusReport, WaypointCommand

FORMATS = ["bag", "db3", "mcap"]
Make = Callable[[str], ForeignBag]
#: A heading read from a quaternion: the quaternion's sin/cos and the reader's atan2 round, each
#: to about an ulp, on angles up to pi (test_bag_roundtrip measured 2.5 ulps at worst over 1e5).
HEADING_TOL = 4 * math.ulp(math.pi)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_foreign_enu_bag_reads_as_ned(foreign_bag: Make, foreign_map: Path, fmt: str) -> None:
    bag = foreign_bag(fmt)
    log = read_bag(bag.path, load_topic_map(foreign_map))
    lv = [r for r in log.of_type(NavSample) if r.vehicle == "lv"]
    # ENU (x, y, z) = (-35, 120, -12), yaw 60 deg from east CCW: NED (120, -35), depth 12, heading 30 deg.
    assert (lv[0].t, lv[0].north, lv[0].east, lv[0].depth) == (T0 + 0.5, 120.0, -35.0, 12.0)
    assert lv[0].heading == pytest.approx(math.pi / 6, abs=HEADING_TOL)
    assert lv[0].speed == 1.5
    # Rolled and pitched: the heading is still pi/2 - yaw; the speed is the horizontal body speed.
    assert (lv[1].north, lv[1].east, lv[1].depth) == (121.5, -34.0, 12.5)
    assert lv[1].heading == pytest.approx(math.pi / 2 - 0.25, abs=1e-12)
    assert lv[1].speed == math.hypot(1.2, 0.5)  # the twist's (x, y) through the same hypot: exact
    # The truth topic says map_ned: read as NED, yaw = heading.
    (truth,) = log.of_type(GroundTruth)
    assert (truth.vehicle, truth.north, truth.east, truth.depth) == ("lv", 118.0, -33.0, 12.25)
    assert truth.heading == pytest.approx(-2.5, abs=HEADING_TOL)
    assert log.report.frames == {"/auv1/odom": "enu", "/auv1/ground_truth/odom": "ned", "/auv2/nav/odom": "enu"}
    assert log.topic_map == load_topic_map(foreign_map)
    assert log.metadata == {}


@pytest.mark.parametrize("fmt", FORMATS)
def test_bad_ranges_are_rejected_and_counted_by_reason(foreign_bag: Make, foreign_map: Path, fmt: str) -> None:
    log = read_bag(foreign_bag(fmt).path, load_topic_map(foreign_map))
    assert log.of_type(RangeMeasurement) == [
        RangeMeasurement(T0 + 10.0, "fv", "lv", 412.5, 2.5),
        RangeMeasurement(T0 + 16.0, "lv", "fv", 1000.25, 2.5),
    ]
    expected = {"absurd": 1, "negative": 1, "not_finite": 1, "self_range": 1, "unknown_modem": 1}
    assert log.report.rejected == {"/auv2/acomms/range": expected}
    assert log.report.rejected_by_reason == expected
    assert log.report.n_rejected == 5
    assert "rejected 5 messages on /auv2/acomms/range (1 absurd, 1 negative, 1 not_finite" in log.report.lines()[1]


@pytest.mark.parametrize("fmt", FORMATS)
def test_stamps_going_backwards_are_sorted_counted_and_warned(
    foreign_bag: Make, foreign_map: Path, fmt: str, caplog: pytest.LogCaptureFixture
) -> None:
    log = read_bag(foreign_bag(fmt).path, load_topic_map(foreign_map))
    fv = [r for r in log.of_type(NavSample) if r.vehicle == "fv"]
    assert [(r.t, r.north) for r in fv] == [(T0 + 1.5, -20.0), (T0 + 2.5, -20.0), (T0 + 3.5, -20.0)]
    assert [r.east for r in fv] == [10.0, 12.0, 11.0]  # the restamped sample moved before the later one
    assert log.report.out_of_order == {"/auv2/nav/odom": 1}
    times = [record_time(r) for r in log.records]
    assert times == sorted(times)
    assert "sorted 1 records whose time went backwards on /auv2/nav/odom" in caplog.text


@pytest.mark.parametrize("fmt", FORMATS)
def test_unknown_topics_are_ignored_and_listed(foreign_bag: Make, foreign_map: Path, fmt: str) -> None:
    log = read_bag(foreign_bag(fmt).path, load_topic_map(foreign_map))
    assert log.report.unknown_topics == {"/auv1/depth": "std_msgs/msg/Float64", "/rosout_note": "std_msgs/msg/String"}
    assert log.report.lines()[-1] == "ignored 2 topics with no role: /auv1/depth, /rosout_note"


def test_a_frame_override_reads_enu_frame_ids_as_ned(foreign_bag: Make) -> None:
    bag = foreign_bag("db3")
    tmap = TopicMap(vehicles=(VehicleTopics("lv", dr="/auv1/odom", frame="ned"),))
    first = read_bag(bag.path, tmap).of_type(NavSample)[0]
    assert (first.north, first.east, first.depth) == (-35.0, 120.0, -12.0)
    assert first.heading == pytest.approx(math.pi / 3, abs=HEADING_TOL)


def test_a_missing_topic_is_an_error_listing_what_the_bag_has(foreign_bag: Make) -> None:
    bag = foreign_bag("bag")
    tmap = TopicMap(vehicles=(VehicleTopics("lv", dr="/auv3/odom"),))
    with pytest.raises(LogFormatError, match=re.escape("no topic '/auv3/odom' (the map's vehicles.lv.dr)")) as info:
        read_bag(bag.path, tmap)
    message = str(info.value)
    assert "the bag has: /auv1/depth (std_msgs/msg/Float64), /auv1/ground_truth/odom (nav_msgs/msg/Odometry)" in message
    assert "/auv2/acomms/range (ros_acomms_msgs/msg/AcousticRange)" in message
    assert "\n" not in message


def test_a_topic_of_the_wrong_type_is_an_error(foreign_bag: Make) -> None:
    tmap = TopicMap(vehicles=(VehicleTopics("lv", dr="/auv1/depth"),))
    with pytest.raises(BagError, match=r"/auv1/depth is std_msgs/msg/Float64, but the map's vehicles\.lv\.dr needs"):
        read_bag(foreign_bag("mcap").path, tmap)


def test_a_foreign_bag_without_a_map_says_how_to_get_one(foreign_bag: Make) -> None:
    bag = foreign_bag("bag")
    with pytest.raises(
        BagError, match=r"holds no coopnav topic map; pass one \(--topics MAP\.toml\), 'coopnav inspect"
    ):
        read_bag(bag.path)


def test_a_map_given_wins_over_the_embedded_one(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "m.bag", {}) as writer:
        writer.write(NavSample(1.0, "lv", 1.0, 2.0, 3.0, 0.5, 1.0))
        writer.write(WaypointCommand(1.0, "lv", 5.0, 6.0, 1.0))
    only = TopicMap(vehicles=(VehicleTopics("renamed", dr="/coopnav/lv/dr"),))
    log = read_bag(tmp_path / "m.bag", only)
    assert [type(r).__name__ for r in log.records] == ["NavSample"]
    assert log.of_type(NavSample)[0].vehicle == "renamed"
    assert log.report.unknown_topics == {"/coopnav/waypoints": "coopnav_msgs/msg/WaypointCommand"}


# --- damaged bags -----------------------------------------------------------------------------


def coopnav_bag(path: Path, n: int = 300) -> Path:
    with BagWriter(path, {"seed": 1}) as writer:
        for k in range(n):
            writer.write(NavSample(k * 0.5, "lv", float(k), 0.0, 1.0, 0.25, 1.0))
    return writer.bag_path


DAMAGED = r"cannot read the bag \(.+\); it is corrupt or truncated: copy or record it again$"


def test_a_truncated_ros1_bag_is_a_one_line_error(tmp_path: Path) -> None:
    path = coopnav_bag(tmp_path / "m.bag")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(LogFormatError, match=re.escape(str(path)) + ": " + DAMAGED):
        read_log(path)


def test_a_truncated_sqlite_bag_is_a_one_line_error(tmp_path: Path) -> None:
    directory = coopnav_bag(tmp_path / "m.db3")
    storage = directory / "m.db3"
    data = storage.read_bytes()
    storage.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match=DAMAGED):
        read_bag(tmp_path / "m.db3")


def test_a_damaged_mcap_chunk_is_caught_by_the_message_count(tmp_path: Path) -> None:
    directory = coopnav_bag(tmp_path / "m.mcap", n=3000)
    storage = directory / "m.mcap"
    data = bytearray(storage.read_bytes())
    # Into a chunk's record framing (a flip inside a message's payload goes unnoticed: no CRCs are checked).
    at = len(data) // 10
    data[at : at + 200] = bytes(b ^ 0x5A for b in data[at : at + 200])
    storage.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r"read \d+ of the 3000 messages the index lists on /coopnav/lv/dr; the bag is"):
        read_bag(directory)


def test_garbage_and_incomplete_bags_are_refused(tmp_path: Path) -> None:
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all" * 64)
    with pytest.raises(BagError, match=r"junk\.bag: cannot read the bag"):
        read_bag(tmp_path / "junk.bag")
    directory = coopnav_bag(tmp_path / "m.mcap", n=5)
    (directory / "metadata.yaml").unlink()
    with pytest.raises(BagError, match=r"no metadata\.yaml, so not a complete ROS2 bag; .*'ros2 bag reindex"):
        read_bag(directory)
    shutil.rmtree(directory)


def test_a_bag_whose_embedded_map_is_broken_is_refused(tmp_path: Path) -> None:
    store = typestore(True)
    with Writer1(tmp_path / "b.bag") as w:
        conn = w.add_connection("/coopnav/topic_map", "std_msgs/msg/String", typestore=store)
        msg = store.types["std_msgs/msg/String"](data="vehicles = 3\n")
        w.write(conn, 0, store.serialize_ros1(msg, "std_msgs/msg/String"))
    with pytest.raises(BagError, match="/coopnav/topic_map is not a valid topic map"):
        read_bag(tmp_path / "b.bag")


# --- one entry point ----------------------------------------------------------------------------


def test_read_log_reads_a_jsonl_log_sorted_with_the_same_report(tmp_path: Path) -> None:
    path = tmp_path / "m.jsonl"
    with MissionLogWriter(path, {"seed": 2}) as writer:
        writer.write(NavSample(2.0, "lv", 0.0, 0.0, 0.0, 0.0, 0.0))
        writer.write(NavSample(1.0, "lv", 1.0, 0.0, 0.0, 0.0, 0.0))
        writer.write(StatusReport(0.5, 1.5, "lv", 0.0, 0.0, 0.0, 0.0, 0.0))
    log = read_log(path)
    assert [type(r).__name__ for r in log.records] == ["NavSample", "StatusReport", "NavSample"]
    assert log.report.out_of_order == {"NavSample": 1}
    assert log.metadata == {"seed": 2}
    assert log.topic_map is None
    with pytest.raises(BagError, match="a topic map applies only to bags"):
        read_log(path, TopicMap())


def test_unstamped_messages_take_their_bag_time(tmp_path: Path) -> None:
    store = typestore(False)
    types = store.types
    directory = tmp_path / "u"
    with Writer2(directory, version=9) as w:
        conn = w.add_connection("/req", STATUS_REQUEST, typestore=store)
        zero = types["builtin_interfaces/msg/Time"](sec=0, nanosec=0)
        head = types["std_msgs/msg/Header"](stamp=zero, frame_id="")
        msg = types[STATUS_REQUEST](header=head, sent=zero, src="fv", dst="lv")
        w.write(conn, 7 * NS, store.serialize_cdr(msg, STATUS_REQUEST))
    log = read_bag(directory, TopicMap(requests=("/req",)))
    assert [r.t_received for r in log.records] == [7.0]  # type: ignore[union-attr]
    assert log.report.unstamped == {"/req": 1}
    assert json.dumps(log.report.lines()) == json.dumps(["gave 1 unstamped messages on /req their bag time"])

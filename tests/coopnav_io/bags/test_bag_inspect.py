"""``coopnav inspect``: topics, roles and a suggested topic map, on a simulated bag and a foreign one."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from conftest import ForeignBag

from coopnav.cli.main import main
from coopnav.io.bags import load_topic_map, read_bag
from coopnav.io.bags.suggest import is_truth_topic, suggest_topic_map, vehicle_of
from coopnav.io.log import read_log
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement

Make = Callable[[str], ForeignBag]


def inspect(capsys: pytest.CaptureFixture[str], *args: str) -> list[str]:
    assert main(["inspect", *args]) == 0
    return capsys.readouterr().out.splitlines()


def test_inspect_a_simulated_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["sim", "long-drift", "--out", str(out), "--duration", "120", "--seed", "3"]) == 0
    capsys.readouterr()
    lines = inspect(capsys, str(out / "mission.bag"))
    log = read_bag(out / "mission.bag")
    assert lines[0].startswith(f"{out / 'mission.bag'}: ROS1 bag, ")
    assert lines[0].endswith(" messages, 0.000 .. 120.000 s")
    rows = {line.split()[0]: line.split() for line in lines[2:] if line.startswith("/coopnav/")}
    assert rows["/coopnav/lv/dr"][1:3] == ["nav_msgs/msg/Odometry", str(len(log.of_type(NavSample)) // 2)]
    assert rows["/coopnav/lv/dr"][-3:] == ["dr", "of", "lv"]
    assert rows["/coopnav/fv/truth"][-3:] == ["truth", "of", "fv"]
    n_ranges = len(log.of_type(RangeMeasurement))
    if n_ranges:  # long-drift ranges within two minutes; if a scenario change stops that, there is no topic
        assert rows["/coopnav/ranges"][1:3] == ["ros_acomms_msgs/msg/AcousticRange", str(n_ranges)]
    else:
        assert "/coopnav/ranges" not in rows
    assert " ".join(rows["/coopnav/metadata"]).endswith("coopnav's own (metadata / topic map)")
    assert "use (embedded map)" in lines[2]
    assert "coopnav ignores 0 topics: none" in lines
    assert lines[-2] == f"the map's 9 topics hold {len(log.records)} messages (the bag's index; none decoded)"
    assert lines[-1].startswith("not screened: ")
    assert "--screen" in lines[-1]
    screened = inspect(capsys, str(out / "mission.bag"), "--screen")
    assert screened[:-2] == lines[:-2]
    assert screened[-2].startswith(f"read {len(log.records)} records: ")
    assert screened[-1] == "nothing sorted, rejected or ignored"


def test_inspect_a_foreign_bag_suggests_a_map_that_reads_it(
    foreign_bag: Make, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = foreign_bag("bag")
    lines = inspect(capsys, str(bag.path))
    assert lines[0] == f"{bag.path}: ROS1 bag, 6 topics, 15 messages, 1722000000.000 .. 1722000016.000 s"
    table = {line.split()[0]: line for line in lines[3:9]}
    assert table["/auv1/odom"].split()[1:3] == ["nav_msgs/msg/Odometry", "2"]
    assert table["/auv1/odom"].endswith("dr of auv1")
    assert table["/auv1/ground_truth/odom"].endswith("truth of auv1")
    assert table["/auv2/nav/odom"].endswith("dr of auv2")
    assert table["/auv2/acomms/range"].split()[1:3] == ["ros_acomms_msgs/msg/AcousticRange", "7"]
    assert table["/auv1/depth"].endswith("ignored")
    assert "coopnav ignores 2 topics: /auv1/depth, /rosout_note" in lines
    assert "/auv1/odom: header.frame_id 'odom'" in lines
    start = lines.index(
        "No topic map: here is a guess. Save it (--suggest MAP.toml writes it), check it, then pass --topics MAP.toml"
    )
    suggestion = "\n".join(lines[start + 2 :]) + "\n"
    assert 'modems = {3 = "modem_3", 7 = "modem_7", 9 = "modem_9"}' in suggestion
    assert "sigma_m = 1.0  # a placeholder" in suggestion
    path = tmp_path / "suggested.toml"
    path.write_text(suggestion, encoding="utf-8")
    log = read_bag(bag.path, load_topic_map(path))
    assert [r.vehicle for r in log.of_type(GroundTruth)] == ["auv1"]
    assert [(r.src, r.dst) for r in log.of_type(RangeMeasurement)] == [
        ("modem_3", "modem_7"),
        ("modem_3", "modem_9"),
        ("modem_7", "modem_3"),
    ]


def test_inspect_with_a_map_reports_what_reading_repaired(
    foreign_bag: Make, foreign_map: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = foreign_bag("mcap")
    lines = inspect(capsys, str(bag.path), "--topics", str(foreign_map), "--screen")
    assert f"use ({foreign_map})" in lines[2]
    assert lines[-4:] == [
        "read 8 records: 1 GroundTruth, 5 NavSample, 2 RangeMeasurement",
        "sorted 1 records whose time went backwards on /auv2/nav/odom",
        "rejected 5 messages on /auv2/acomms/range (1 absurd, 1 negative, 1 not_finite, 1 self_range, 1 unknown_modem)",
        "ignored 2 topics with no role: /auv1/depth, /rosout_note",
    ]


def test_inspect_a_map_naming_a_missing_topic_says_so(
    foreign_bag: Make, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = foreign_bag("db3")
    path = tmp_path / "m.toml"
    path.write_text('[vehicles.lv]\ndr = "/auv1/odom"\ntruth = "/nowhere"\n', encoding="utf-8")
    lines = inspect(capsys, str(bag.path), "--topics", str(path))
    assert lines[-1] == "missing from the bag: /nowhere"


def test_inspect_a_jsonl_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["sim", "thesis-raster", "--out", str(out), "--duration", "20", "--format", "jsonl"]) == 0
    capsys.readouterr()
    lines = inspect(capsys, str(out / "mission.jsonl"))
    assert lines[0].startswith(f"{out / 'mission.jsonl'}: coopnav JSONL mission log, ")
    assert lines[0].endswith(" records, 0.000 .. 20.000 s")
    log = read_log(out / "mission.jsonl")
    assert lines[0].endswith(f"log, {len(log.records)} records, 0.000 .. 20.000 s")
    assert ["GroundTruth", str(len(log.of_type(GroundTruth)))] in [line.split() for line in lines]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["nope.bag"], "coopnav inspect: error: cannot read nope.bag: no such file"),
        (["x.csv"], "coopnav inspect: error: x.csv: not a bag; coopnav reads .bag (ROS1), .db3 or .mcap (ROS2)"),
        (["x.bag", "--topics", "absent.toml"], "coopnav inspect: error: cannot read topic map absent.toml"),
    ],
)
def test_errors_are_one_line(
    args: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["inspect", *args]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(expected)


@pytest.mark.parametrize(
    ("topic", "vehicle", "truth"),
    [
        ("/auv1/odom", "auv1", False),
        ("/auv1/ground_truth/odom", "auv1", True),
        ("/gt/lv", "lv", True),
        ("/coopnav/fv/truth", "fv", True),
        ("/odometry/filtered", "x", False),
        ("/sentry/nav/groundtruth", "sentry", True),
        ("/lengths/odom", "lengths", False),  # "gt" must be a whole name part
        ("/robot1/vicon/odom", "robot1", True),  # motion capture is truth
        ("/mocap/robot2/odom", "robot2", True),
        ("/robot3/optitrack", "robot3", True),
        ("/robot1/odom", "robot1", False),
        ("/victor/odom", "victor", False),  # "vicon" must be a whole name part
    ],
)
def test_roles_and_vehicles_are_guessed_from_names(topic: str, vehicle: str, truth: bool) -> None:
    assert vehicle_of(topic, "x") == vehicle
    assert is_truth_topic(topic) == truth


def test_nothing_usable_gives_no_suggestion() -> None:
    suggestion = suggest_topic_map({"/a": "std_msgs/msg/String"}, {})
    assert suggestion.topic_map is None
    assert suggestion.to_toml() == ""
    two = suggest_topic_map({"/a/odom": "nav_msgs/msg/Odometry", "/a/odom2": "nav_msgs/msg/Odometry"}, {})
    assert two.notes == ("/a/odom2 (Odometry) left out: /a/odom is already a's dr",)

"""Issue 13's reproduction: a marine log whose DR is not Odometry, through the CLI a user runs.

Before, a map naming an ``auv_msgs/NavSts`` DR topic failed with "needs
nav_msgs/msg/Odometry"; now it reads, and a topic of a type no role reads is
one line naming the topic, its type and the types the role reads, with the
bag left as it was.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from filetree import digest
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from coopnav.cli.main import main
from coopnav.io.bags import msgdefs

NS = 1_000_000_000
T0 = 1_722_000_000


def _write(path: Path) -> None:
    store = get_typestore(Stores.ROS1_NOETIC)
    for name, text in (
        ("NED", msgdefs.NED_MSG),
        ("RPY", msgdefs.RPY_MSG),
        ("DecimalLatLon", msgdefs.DECIMAL_LAT_LON_MSG),
    ):
        store.register(get_types_from_msg(text, f"auv_msgs/msg/{name}"))
    store.register(get_types_from_msg(msgdefs.AUV_NAVSTS_MSG, msgdefs.AUV_NAVSTS))
    t = store.types
    ned, rpy, latlon = t["auv_msgs/msg/NED"], t["auv_msgs/msg/RPY"], t["auv_msgs/msg/DecimalLatLon"]
    with Writer(path) as w:
        nav = w.add_connection("/nessie/nav/nav_sts", msgdefs.AUV_NAVSTS, typestore=store)
        depth = w.add_connection("/nessie/depth", "std_msgs/msg/Float64", typestore=store)
        for k in range(3):
            ns = (T0 + k) * NS
            stamp = t["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=0)
            msg: Any = t[msgdefs.AUV_NAVSTS](
                header=t["std_msgs/msg/Header"](seq=k, stamp=stamp, frame_id="world"),
                global_position=latlon(latitude=55.9, longitude=-3.2), origin=latlon(latitude=55.9, longitude=-3.2),
                position=ned(north=float(k), east=0.0, depth=2.0), altitude=4.0,
                body_velocity=t["geometry_msgs/msg/Point"](x=1.0, y=0.0, z=0.0),
                orientation=rpy(roll=0.0, pitch=0.0, yaw=0.0), orientation_rate=rpy(roll=0.0, pitch=0.0, yaw=0.0),
                position_variance=ned(north=0.0, east=0.0, depth=0.0),
                orientation_variance=rpy(roll=0.0, pitch=0.0, yaw=0.0), status=15,
            )  # fmt: skip
            w.write(nav, ns, store.serialize_ros1(msg, msgdefs.AUV_NAVSTS))
            w.write(depth, ns, store.serialize_ros1(t["std_msgs/msg/Float64"](data=2.0), "std_msgs/msg/Float64"))


@pytest.fixture
def marine_bag(tmp_path: Path) -> Path:
    path = tmp_path / "nessie.bag"
    _write(path)
    return path


def test_inspect_reads_a_navsts_dr_topic(marine_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    topics = tmp_path / "map.toml"
    topics.write_text('[vehicles.nessie]\ndr = "/nessie/nav/nav_sts"\n', encoding="utf-8")
    before = digest(marine_bag)
    assert main(["inspect", str(marine_bag), "--topics", str(topics), "--screen"]) == 0
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert "NavSample" in out
    assert digest(marine_bag) == before


def test_a_mapped_topic_of_an_unread_type_is_one_line(
    marine_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    topics = tmp_path / "map.toml"
    topics.write_text('[vehicles.nessie]\ndr = "/nessie/depth"\n', encoding="utf-8")
    before = digest(marine_bag)
    assert main(["inspect", str(marine_bag), "--topics", str(topics)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = err.strip().splitlines()
    assert "/nessie/depth is std_msgs/msg/Float64, but the map's vehicles.nessie.dr needs one of " in line
    assert "auv_msgs/msg/NavSts" in line
    assert digest(marine_bag) == before

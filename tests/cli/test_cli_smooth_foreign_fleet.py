"""Issue 13's must-show: a foreign multi-robot bag with a fixed beacon smooths from the CLI, no Python.

The bag is what a lab's recording gives, written here with rosbags directly
(never by coopnav): three robots with ENU ``nav_msgs/Odometry`` DR that drifts,
``geometry_msgs/PoseStamped`` motion-capture truth (ENU, the same world frame),
and one ``AcousticRange`` topic with ranges between the robots and to one fixed
beacon, each link with its own noise (0.05 m to 0.25 m). The user's map gives
the beacon's ENU survey and the per-link sigmas; ``coopnav smooth`` does the rest.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from filetree import digest
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from coopnav.cli.main import main
from coopnav.io.bags import load_topic_map, msgdefs
from coopnav.io.log import read_log
from coopnav.messages import RangeMeasurement

T0_NS = 1_722_000_000 * 10**9  # a 2024 epoch second, as real bags are stamped
NS = 10**9
ROBOTS = ("robot1", "robot2", "robot3")
BEACON, BEACON_ID = "bcn1", 9
BEACON_ENU = (30.0, 40.0, -10.0)  # x east, y north, z up (m): the survey as the lab's ENU tools list it
DEPTH_M = 2.0
DURATION_S = 120
RANGE_EVERY_S = 2
CENTRES = ((0.0, 0.0), (60.0, 10.0), (20.0, 70.0))  # (east, north) of each robot's circle (m)
RADIUS_M = 15.0
RATES = (0.02, -0.025, 0.03)  # rad/s
DRIFTS = ((0.04, -0.02), (-0.03, 0.05), (0.02, 0.03))  # DR's drift velocity (east, north; m/s)
#: Each link's true one-sigma noise (m): the beacon's links and robot1~robot3 five times the others'.
LINK_SIGMA_M = {
    ("robot1", "robot2"): 0.05,
    ("robot2", "robot3"): 0.05,
    ("robot1", "robot3"): 0.25,
    ("bcn1", "robot1"): 0.25,
    ("bcn1", "robot2"): 0.25,
}
#: The topic's sigma, for the one link the map does not name (bcn1~robot3).
TOPIC_SIGMA_M = 0.1
LINKS = (*LINK_SIGMA_M, ("bcn1", "robot3"))
MAP = f"""
[vehicles.robot1]
dr = "/robot1/odom"
truth = "/robot1/vicon/pose"

[vehicles.robot2]
dr = "/robot2/odom"
truth = "/robot2/vicon/pose"

[vehicles.robot3]
dr = "/robot3/odom"
truth = "/robot3/vicon/pose"

[[ranges]]
topic = "/acomms/range"
sigma_m = {TOPIC_SIGMA_M}
modems = {{1 = "robot1", 2 = "robot2", 3 = "robot3", {BEACON_ID} = "{BEACON}"}}
link_sigma_m = {{{", ".join(f'"{b}~{a}" = {s}' for (a, b), s in LINK_SIGMA_M.items())}}}

[beacons.{BEACON}]
frame = "enu"
x = {BEACON_ENU[0]}
y = {BEACON_ENU[1]}
z = {BEACON_ENU[2]}
"""


def truth_at(k: int, t: float) -> tuple[float, float, float]:
    """Robot ``k``'s true (east, north) and ENU yaw at ``t`` s."""
    (ce, cn), w = CENTRES[k], RATES[k]
    yaw = w * t + math.copysign(math.pi / 2, w)  # the circle's tangent, in the sense of travel
    return ce + RADIUS_M * math.cos(w * t), cn + RADIUS_M * math.sin(w * t), yaw


def _enu_of(end: str, t: float) -> tuple[float, float, float]:
    if end == BEACON:
        return BEACON_ENU
    east, north, _ = truth_at(ROBOTS.index(end), t)
    return east, north, -DEPTH_M


class _Recorder:
    """A lab's recording script: rosbags' ROS1 writer with ros_acomms' types registered."""

    def __init__(self, path: Path) -> None:
        self.store = get_typestore(Stores.ROS1_NOETIC)
        self.store.register(get_types_from_msg(msgdefs.CST_MSG, msgdefs.CST))
        self.store.register(get_types_from_msg(msgdefs.ACOUSTIC_RANGE_MSG, msgdefs.ACOUSTIC_RANGE))
        self.t = self.store.types
        self.writer = Writer(path)
        self.writer.open()
        self.conns: dict[str, Any] = {}

    def header(self, ns: int, frame_id: str) -> Any:
        stamp = self.t["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)
        return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id)

    def put(self, topic: str, msgtype: str, ns: int, msg: Any) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)
        self.writer.write(self.conns[topic], ns, self.store.serialize_ros1(msg, msgtype))

    def pose(self, xyz: tuple[float, float, float], yaw: float) -> Any:
        x, y, z, w = Rotation.from_euler("z", yaw).as_quat()
        t = self.t
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
            orientation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        )

    def odometry(self, topic: str, ns: int, xyz: tuple[float, float, float], yaw: float, speed: float) -> None:
        t = self.t
        vec = t["geometry_msgs/msg/Vector3"]
        twist = t["geometry_msgs/msg/Twist"](linear=vec(x=speed, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0))
        msg = t["nav_msgs/msg/Odometry"](
            header=self.header(ns, "odom"), child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(xyz, yaw), covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )  # fmt: skip
        self.put(topic, "nav_msgs/msg/Odometry", ns, msg)

    def pose_stamped(self, topic: str, ns: int, xyz: tuple[float, float, float], yaw: float) -> None:
        msg = self.t["geometry_msgs/msg/PoseStamped"](header=self.header(ns, "world"), pose=self.pose(xyz, yaw))
        self.put(topic, "geometry_msgs/msg/PoseStamped", ns, msg)

    def acoustic_range(self, topic: str, ns: int, src: int, dest: int, range_m: float) -> None:
        cst_cls, time = self.t[msgdefs.CST], self.t["builtin_interfaces/msg/Time"]
        fields: dict[str, Any] = {name: 0 for name in cst_cls.__dataclass_fields__ if name != "__msgtype__"}  # type: ignore[attr-defined]
        cst = cst_cls(**(fields | {"toa": time(sec=ns // NS, nanosec=ns % NS), "src": src, "dest": dest}))
        msg = self.t[msgdefs.ACOUSTIC_RANGE](
            header=self.header(ns, "modem"), measurement_type=2, speed_of_sound_source=1, src=src, dest=dest,
            owtt=range_m / 1500.0, tat=0.0, range_m=range_m, speed_of_sound_ms=1500.0, cst=cst,
        )  # fmt: skip
        self.put(topic, msgdefs.ACOUSTIC_RANGE, ns, msg)


def _modem(end: str) -> int:
    return BEACON_ID if end == BEACON else ROBOTS.index(end) + 1


def write_bag(path: Path, seed: int = 11) -> Path:
    """The three-robot, one-beacon bag: DR and truth at 1 Hz, a range every 2 s cycling over the links."""
    rng = np.random.default_rng(seed)
    rec = _Recorder(path)
    for s in range(DURATION_S + 1):
        ns = T0_NS + s * NS
        for k, name in enumerate(ROBOTS):
            east, north, yaw = truth_at(k, s)
            de, dn = DRIFTS[k]
            rec.odometry(f"/{name}/odom", ns, (east + de * s, north + dn * s, -DEPTH_M), yaw, RADIUS_M * abs(RATES[k]))
            rec.pose_stamped(f"/{name}/vicon/pose", ns, (east, north, -DEPTH_M), yaw)
        if s % RANGE_EVERY_S == 0 and s > 0:
            a, b = LINKS[(s // RANGE_EVERY_S) % len(LINKS)]
            sigma = LINK_SIGMA_M.get((a, b), TOPIC_SIGMA_M)
            slant = math.dist(_enu_of(a, s), _enu_of(b, s)) + float(rng.normal(0.0, sigma))
            rec.acoustic_range("/acomms/range", ns, _modem(a), _modem(b), slant)
    rec.writer.close()
    return path


@pytest.fixture(scope="module")
def bag_and_map(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("foreign_fleet")
    map_path = root / "map.toml"
    map_path.write_text(MAP, encoding="utf-8")
    return write_bag(root / "lab.bag"), map_path


def test_the_per_link_sigma_reaches_every_range(bag_and_map: tuple[Path, Path]) -> None:
    bag, map_path = bag_and_map
    log = read_log(bag, load_topic_map(map_path))
    ranges = log.of_type(RangeMeasurement)
    assert {(r.src, r.dst) for r in ranges} == set(LINKS)
    for r in ranges:
        assert r.sigma_m == LINK_SIGMA_M.get((r.src, r.dst), TOPIC_SIGMA_M), r
    # The beacon travels with the log, converted from its ENU survey to NED.
    assert log.topic_map is not None
    (beacon,) = log.topic_map.beacons
    assert (beacon.name, beacon.north, beacon.east, beacon.depth) == (BEACON, 40.0, 30.0, 10.0)


def test_the_fleet_and_beacon_smooth_from_the_cli(
    bag_and_map: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag, map_path = bag_and_map
    before = digest(bag), digest(map_path)
    out = tmp_path / "out"
    assert main(["smooth", str(bag), "--topics", str(map_path), "--out", str(out)]) == 0
    assert "Traceback" not in capsys.readouterr().err
    assert (digest(bag), digest(map_path)) == before
    summary = json.loads((out / "fleet.json").read_text())
    assert summary["vehicles"] == list(ROBOTS)
    assert [s["vehicle"] for s in summary["scores"]] == list(ROBOTS)
    assert summary["unranged"] == []
    assert summary["unplaced"] == {}
    assert summary["beacons"] == {BEACON: {"north_m": 40.0, "east_m": 30.0, "depth_m": 10.0, "sigma_m": 1e-3}}
    assert "fixed beacons" in summary["gauge"]
    assert "absolute" in summary["gauge"]
    assert summary["ranges_used"] == summary["ranges_in_log"] == DURATION_S // RANGE_EVERY_S
    # The beacon fixes the frame: without any alignment every robot's track beats its DR.
    for score in summary["scores"]:
        assert score["raw_rmse_m"] < score["dr_rmse_m"], score
    assert sorted(p.name for p in (out / "tracks").iterdir()) == sorted(
        f"{v}.{ext}" for v in ROBOTS for ext in ("csv", "tum")
    )


def test_without_the_beacons_position_its_ranges_are_named_unused(
    bag_and_map: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without ``[beacons.bcn1]``: a one-line warning names the beacon and the fix; the priors hold the frame."""
    bag, map_path = bag_and_map
    no_beacon = tmp_path / "no_beacon.toml"
    no_beacon.write_text(map_path.read_text(encoding="utf-8").split(f"[beacons.{BEACON}]")[0], encoding="utf-8")
    out = tmp_path / "out"
    assert main(["smooth", str(bag), "--topics", str(no_beacon), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    beacon_ranges = sum(1 for s in range(RANGE_EVERY_S, DURATION_S + 1, RANGE_EVERY_S)
                        if BEACON in LINKS[(s // RANGE_EVERY_S) % len(LINKS)])  # fmt: skip
    line = f"{beacon_ranges} ranges to 'bcn1', which has no DR and no position: unused; if it is a fixed beacon, "
    assert f"coopnav smooth: {line}give [beacons.bcn1] north and east in the topic map\n" in err
    summary = json.loads((out / "fleet.json").read_text())
    assert summary["unplaced"] == {BEACON: beacon_ranges}
    assert summary["beacons"] == {}
    assert "origin priors" in summary["gauge"]


def test_a_converted_log_keeps_the_beacon_and_smooths_the_same(bag_and_map: tuple[Path, Path], tmp_path: Path) -> None:
    """``coopnav convert`` to JSONL and back to a bag: the beacon comes along, the fleet's scores do not move."""
    bag, map_path = bag_and_map
    jsonl, again = tmp_path / "lab.jsonl", tmp_path / "again.bag"
    assert main(["convert", str(bag), str(jsonl), "--topics", str(map_path)]) == 0
    assert main(["convert", str(jsonl), str(again)]) == 0
    outs = {}
    for name, argv in (("bag", [str(bag), "--topics", str(map_path)]), ("jsonl", [str(jsonl)]),
                       ("again", [str(again)])):  # fmt: skip
        assert main(["smooth", *argv, "--out", str(tmp_path / name)]) == 0
        outs[name] = json.loads((tmp_path / name / "fleet.json").read_text())
    for name in ("jsonl", "again"):
        assert outs[name]["beacons"] == outs["bag"]["beacons"]
        assert outs[name]["unplaced"] == {}
        assert outs[name]["ranges_used"] == outs["bag"]["ranges_used"]
        # The beacon is in the graph: it fixes the frame, so without alignment every robot beats its DR.
        assert all(score["raw_rmse_m"] < score["dr_rmse_m"] for score in outs[name]["scores"])
    # JSONL holds the records exactly (repr floats): the same graph, the same numbers to the digit. (A bag
    # holds the heading as a quaternion, rounded in its last bits, so the bag read back is not compared so.)
    assert outs["jsonl"]["scores"] == outs["bag"]["scores"]

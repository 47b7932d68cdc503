"""Shared fixtures: a bag written the way a ROS user would, with rosbags directly (no coopnav writer)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from coopnav.io.bags import msgdefs

T0 = 1_722_000_000  # a 2024 epoch second, as real bags are stamped
NS = 1_000_000_000


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Intrinsic ZYX (yaw, pitch, roll) as (x, y, z, w), computed by scipy as an independent reference."""
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    return float(x), float(y), float(z), float(w)


@dataclass
class ForeignBag:
    """What the foreign bag holds, to assert against."""

    path: Path
    # (bag ns, stamp ns, frame_id, x, y, z, quaternion, vx, vy)
    odometry: dict[str, list[tuple[int, int, str, float, float, float, tuple[float, ...], float, float]]] = field(
        default_factory=dict
    )
    ranges: list[tuple[int, int, int, float]] = field(default_factory=list)  # (stamp ns, src, dest, range)


class _Bag:
    """A rosbags writer for ROS1 or ROS2, as a user's recording script would use it."""

    def __init__(self, path: Path, fmt: str) -> None:
        self.ros1 = fmt == "bag"
        self.store = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        # The user's workspace has ros_acomms_msgs built: register its types the way rosbags' docs show.
        self.store.register(get_types_from_msg(msgdefs.CST_MSG, msgdefs.CST))
        self.store.register(get_types_from_msg(msgdefs.ACOUSTIC_RANGE_MSG, msgdefs.ACOUSTIC_RANGE))
        if self.ros1:
            self.writer: Writer1 | Writer2 = Writer1(path)
        else:
            plugin = StoragePlugin.SQLITE3 if fmt == "db3" else StoragePlugin.MCAP
            self.writer = Writer2(path, version=9, storage_plugin=plugin)
        self.writer.open()
        self.conns: dict[str, Any] = {}
        self.t = self.store.types

    def time(self, ns: int) -> Any:
        return self.t["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)

    def header(self, ns: int, frame_id: str) -> Any:
        if self.ros1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=self.time(ns), frame_id=frame_id)
        return self.t["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame_id)

    def put(self, topic: str, msgtype: str, ns: int, msg: Any) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)
        raw = self.store.serialize_ros1(msg, msgtype) if self.ros1 else self.store.serialize_cdr(msg, msgtype)
        self.writer.write(self.conns[topic], ns, raw)

    def odometry(self, topic: str, bag_ns: int, stamp_ns: int, frame_id: str, xyz: tuple[float, float, float],
                 q: tuple[float, ...], v: tuple[float, float]) -> None:  # fmt: skip
        t = self.t
        vec = t["geometry_msgs/msg/Vector3"]
        msg = t["nav_msgs/msg/Odometry"](
            header=self.header(stamp_ns, frame_id),
            child_frame_id="base_link",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=t["geometry_msgs/msg/Pose"](
                    position=t["geometry_msgs/msg/Point"](x=xyz[0], y=xyz[1], z=xyz[2]),
                    orientation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
                covariance=np.zeros(36),
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](
                twist=t["geometry_msgs/msg/Twist"](linear=vec(x=v[0], y=v[1], z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
                covariance=np.zeros(36),
            ),
        )
        self.put(topic, "nav_msgs/msg/Odometry", bag_ns, msg)

    def acoustic_range(self, topic: str, ns: int, src: int, dest: int, range_m: float) -> None:
        cst_cls = self.t[msgdefs.CST]
        fields = {name: 0 for name in cst_cls.__dataclass_fields__ if name != "__msgtype__"}  # type: ignore[attr-defined]
        cst = cst_cls(**(fields | {"toa": self.time(ns), "src": src, "dest": dest}))
        msg = self.t[msgdefs.ACOUSTIC_RANGE](
            header=self.header(ns, "modem"), measurement_type=2, speed_of_sound_source=1, src=src, dest=dest,
            owtt=range_m / 1500.0, tat=0.0, range_m=range_m, speed_of_sound_ms=1500.0, cst=cst,
        )  # fmt: skip
        self.put(topic, msgdefs.ACOUSTIC_RANGE, ns, msg)

    def close(self) -> None:
        self.writer.close()


FOREIGN_MAP = """
[vehicles.lv]
dr = "/auv1/odom"
truth = "/auv1/ground_truth/odom"

[vehicles.fv]
dr = "/auv2/nav/odom"

[[ranges]]
topic = "/auv2/acomms/range"
sigma_m = 2.5
max_range_m = 5000.0
modems = {3 = "fv", 7 = "lv"}
"""


def _write_foreign(path: Path, fmt: str) -> ForeignBag:
    bag = _Bag(path, fmt)
    out = ForeignBag(path)
    # The leader: ENU DR (REP-103 "odom"), one sample pitched and rolled, and NED ground truth.
    rows: list[tuple[str, int, int, str, tuple[float, float, float], tuple[float, ...], tuple[float, float]]] = [
        ("/auv1/odom", 0, 0, "odom", (-35.0, 120.0, -12.0), quaternion_from_rpy(0.0, 0.0, math.pi / 3), (1.5, 0.0)),
        ("/auv1/odom", 1, 1, "odom", (-34.0, 121.5, -12.5), quaternion_from_rpy(0.1, -0.2, 0.25), (1.2, 0.5)),
        ("/auv1/ground_truth/odom", 0, 0, "map_ned", (118.0, -33.0, 12.25),
         quaternion_from_rpy(0.0, 0.0, -2.5), (0.0, 0.0)),
        # The follower: its driver restamps late, so one stamp goes backwards though the bag time does not.
        ("/auv2/nav/odom", 0, 1, "odom", (10.0, -20.0, -5.0), quaternion_from_rpy(0.0, 0.0, 0.0), (1.0, 0.0)),
        ("/auv2/nav/odom", 1, 3, "odom", (11.0, -20.0, -5.0), quaternion_from_rpy(0.0, 0.0, 0.0), (1.0, 0.0)),
        ("/auv2/nav/odom", 2, 2, "odom", (12.0, -20.0, -5.0), quaternion_from_rpy(0.0, 0.0, 0.0), (1.0, 0.0)),
    ]  # fmt: skip
    for topic, bag_s, stamp_s, frame_id, xyz, q, v in rows:
        bag_ns, stamp_ns = (T0 + bag_s) * NS, (T0 + stamp_s) * NS + NS // 2
        bag.odometry(topic, bag_ns, stamp_ns, frame_id, xyz, q, v)
        out.odometry.setdefault(topic, []).append((bag_ns, stamp_ns, frame_id, *xyz, q, *v))
    ranges = [(3, 7, 412.5), (3, 7, float("nan")), (3, 7, -1.0), (3, 7, 25_000.0), (3, 9, 300.0), (3, 3, 0.5),
              (7, 3, 1000.25)]  # fmt: skip
    for i, (src, dest, value) in enumerate(ranges):
        ns = (T0 + 10 + i) * NS
        bag.acoustic_range("/auv2/acomms/range", ns, src, dest, value)
        out.ranges.append((ns, src, dest, value))
    # Topics coopnav has no use for.
    bag.put("/auv1/depth", "std_msgs/msg/Float64", T0 * NS, bag.t["std_msgs/msg/Float64"](data=12.0))
    bag.put("/rosout_note", "std_msgs/msg/String", T0 * NS, bag.t["std_msgs/msg/String"](data="hello"))
    bag.close()
    return out


@pytest.fixture
def foreign_bag(tmp_path: Path) -> Callable[[str], ForeignBag]:
    """Write the foreign bag in one format: ``"bag"`` (ROS1), ``"db3"`` or ``"mcap"`` (ROS2 directories)."""

    def make(fmt: str) -> ForeignBag:
        path = tmp_path / ("foreign.bag" if fmt == "bag" else f"foreign_{fmt}")
        return _write_foreign(path, fmt)

    return make


@pytest.fixture
def foreign_map(tmp_path: Path) -> Path:
    """The topic map a user would write for the foreign bag."""
    path = tmp_path / "foreign.toml"
    path.write_text(FOREIGN_MAP, encoding="utf-8")
    return path

"""DR and truth of every supported type, NED and ENU, through read_log on bags written with rosbags directly."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.errors import ConfigError
from coopnav.io.bags import BagError, TopicMap, VehicleTopics, msgdefs, topic_map_from_mapping
from coopnav.io.bags.navtypes import DR_TYPES, TRUTH_TYPES
from coopnav.io.bags.odometry import FrameChoice
from coopnav.io.bags.twist import GAP_WARN_S
from coopnav.io.log import read_log
from coopnav.io.parsing import parse_toml
from coopnav.messages import GroundTruth, NavSample

NS = 1_000_000_000
T0 = 1_722_000_000  # a 2024 epoch second, as real bags are stamped
FORMATS = ["bag", "mcap"]
# The pose every test expects back (NED): well off the axes, heading in the south-east quadrant.
NORTH, EAST, DEPTH, HEADING = 120.5, -33.25, 12.75, 2.5
SURGE, SWAY = 1.5, 0.5
#: A heading wrapped by wrap_scalar: + pi, a modulo (exact) and - pi round on values up to 2 pi.
WRAP_TOL = float_tolerance(2 * math.pi, 2)
#: A heading through an ENU quaternion and back: pi/2 - h, sin and cos of the half angle, six products
#: and sums, atan2, pi/2 - yaw, and the wrap, on angles up to 2 pi.
QUATERNION_TOL = float_tolerance(2 * math.pi, 3 * LIBM_ULPS + 10)
#: hypot is within an ulp of the exact value.
SPEED_TOL = float_tolerance(math.hypot(SURGE, SWAY), 1)

# The user's workspace has these packages built: their types are registered from the .msg text.
_MARINE = [
    (f"{pkg}/msg/{name}", text)
    for pkg in ("auv_msgs", "cola2_msgs")
    for name, text in (
        ("NED", msgdefs.NED_MSG),
        ("RPY", msgdefs.RPY_MSG),
        ("DecimalLatLon", msgdefs.DECIMAL_LAT_LON_MSG),
    )
] + [
    (msgdefs.AUV_NAVSTS, msgdefs.AUV_NAVSTS_MSG),
    (msgdefs.COLA2_NAVSTS, msgdefs.COLA2_NAVSTS_MSG),
    ("ds_core_msgs/msg/DsHeader", msgdefs.DS_HEADER_MSG),
    (msgdefs.DS_NAVSTATE, msgdefs.DS_NAVSTATE_MSG),
]


class _Bag:
    """A rosbags writer as a user's recording script would use it."""

    def __init__(self, path: Path, fmt: str) -> None:
        self.ros1 = fmt == "bag"
        self.path = path
        self.store = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        for name, text in _MARINE:
            self.store.register(get_types_from_msg(text, name))
        if self.ros1:
            self.writer: Writer1 | Writer2 = Writer1(path)
        else:
            self.writer = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.conns: dict[str, Any] = {}
        self.t = self.store.types

    def header(self, ns: int, frame_id: str) -> Any:
        stamp = self.t["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)
        if self.ros1:
            return self.t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame_id)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def put(self, topic: str, msgtype: str, ns: int, msg: Any) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)
        raw = self.store.serialize_ros1(msg, msgtype) if self.ros1 else self.store.serialize_cdr(msg, msgtype)
        self.writer.write(self.conns[topic], ns, raw)

    def vec(self, x: float, y: float, z: float) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def pose(self, xyz: tuple[float, float, float], yaw: float) -> Any:
        quat = self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        return self.t["geometry_msgs/msg/Pose"](position=self.t["geometry_msgs/msg/Point"](*xyz), orientation=quat)

    def navsts(self, msgtype: str, ns: int, north: float, east: float, depth: float, yaw: float) -> Any:
        pkg = msgtype.split("/", maxsplit=1)[0]
        t = self.t
        ned, rpy, latlon = t[f"{pkg}/msg/NED"], t[f"{pkg}/msg/RPY"], t[f"{pkg}/msg/DecimalLatLon"]
        fields: dict[str, Any] = {
            "header": self.header(ns, "world_ned"),
            "global_position": latlon(latitude=41.7, longitude=3.0),
            "origin": latlon(latitude=41.7, longitude=3.0),
            "position": ned(north=north, east=east, depth=depth),
            "altitude": 5.0,
            "body_velocity": t["geometry_msgs/msg/Point"](x=SURGE, y=SWAY, z=0.0),
            "orientation": rpy(roll=0.05, pitch=-0.1, yaw=yaw),
            "orientation_rate": rpy(roll=0.0, pitch=0.0, yaw=0.0),
            "position_variance": ned(north=1.0, east=1.0, depth=0.01),
            "orientation_variance": rpy(roll=0.0, pitch=0.0, yaw=0.0),
        }
        if pkg == "auv_msgs":
            fields["status"] = 15
        return t[msgtype](**fields)

    def navstate(self, ns: int, north: float, east: float, depth: float, heading: float) -> Any:
        t = self.t
        ds = t["ds_core_msgs/msg/DsHeader"](
            io_time=t["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS),
            source_uuid=np.zeros(16, dtype=np.uint8),
        )
        return t[msgdefs.DS_NAVSTATE](
            header=self.header(ns, "odom"), ds_header=ds, lat=41.5, lon=-70.6, northing=north, easting=east,
            down=depth, roll=0.0, pitch=0.0, heading=heading, surge_u=SURGE, sway_v=SWAY, heave_w=0.0, p=0.0, q=0.0,
            r=0.0, orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )  # fmt: skip

    def close(self) -> None:
        self.writer.close()


Make = Callable[[str], _Bag]


@pytest.fixture
def bag(tmp_path: Path) -> Make:
    def make(fmt: str) -> _Bag:
        return _Bag(tmp_path / ("nav.bag" if fmt == "bag" else "nav_mcap"), fmt)

    return make


def _read(b: _Bag, *vehicles: VehicleTopics) -> tuple[list[Any], Any]:
    b.close()
    log = read_log(b.path, TopicMap(vehicles=vehicles))
    return list(log.records), log.report


def test_the_supported_types_are_exposed_for_the_map_suggester() -> None:
    assert DR_TYPES[0] == TRUTH_TYPES[0] == msgdefs.ODOMETRY  # the type coopnav writes first
    assert {msgdefs.AUV_NAVSTS, msgdefs.COLA2_NAVSTS, msgdefs.DS_NAVSTATE, msgdefs.TWIST_STAMPED} <= set(DR_TYPES)
    assert {msgdefs.POSE_STAMPED, msgdefs.POSE_COV_STAMPED} <= set(TRUTH_TYPES)


@pytest.mark.parametrize("ros1", [True, False])
def test_every_type_is_in_the_fallback_typestore_for_bags_without_definitions(ros1: bool) -> None:
    types = msgdefs.typestore(ros1).types
    for msgtype in (*DR_TYPES, *TRUTH_TYPES):
        assert msgtype in types
    # Nested types resolve inside their own package: auv_msgs' NED is not cola2_msgs'.
    for navsts in (msgdefs.AUV_NAVSTS, msgdefs.COLA2_NAVSTS):
        package = navsts.split("/", maxsplit=1)[0]
        field = types[navsts].__dataclass_fields__["position"]  # type: ignore[attr-defined]
        assert field.type == f"{package}__msg__NED"  # rosbags' generated class name


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("msgtype", [msgdefs.AUV_NAVSTS, msgdefs.COLA2_NAVSTS])
def test_navsts_is_ned_by_definition(bag: Make, fmt: str, msgtype: str) -> None:
    b = bag(fmt)
    b.put("/sparus/navigator/navigation", msgtype, T0 * NS, b.navsts(msgtype, T0 * NS, NORTH, EAST, DEPTH, HEADING))
    records, report = _read(b, VehicleTopics("sparus", dr="/sparus/navigator/navigation"))
    (s,) = records
    assert isinstance(s, NavSample)
    assert (s.t, s.vehicle, s.north, s.east, s.depth) == (T0, "sparus", NORTH, EAST, DEPTH)
    # RPY is float32: the heading comes back as the float32 nearest 2.5 rad, then wrapped.
    assert s.heading == pytest.approx(float(np.float32(HEADING)), abs=WRAP_TOL)
    assert s.speed == pytest.approx(math.hypot(SURGE, SWAY), abs=SPEED_TOL)
    assert report.frames == {"/sparus/navigator/navigation": "ned"}


@pytest.mark.parametrize("fmt", FORMATS)
def test_ds_navstate_is_ned_and_its_heading_wraps(bag: Make, fmt: str) -> None:
    b = bag(fmt)
    heading = HEADING + 2 * math.pi  # a navigator that does not wrap: coopnav does
    b.put("/sentry/nav/navstate", msgdefs.DS_NAVSTATE, T0 * NS, b.navstate(T0 * NS, NORTH, EAST, DEPTH, heading))
    records, report = _read(b, VehicleTopics("sentry", dr="/sentry/nav/navstate"))
    (s,) = records
    assert isinstance(s, NavSample)
    assert (s.north, s.east, s.depth) == (NORTH, EAST, DEPTH)
    assert s.heading == pytest.approx(HEADING, abs=WRAP_TOL)
    assert s.speed == pytest.approx(math.hypot(SURGE, SWAY), abs=SPEED_TOL)
    assert report.frames == {"/sentry/nav/navstate": "ned"}  # though its frame_id, "odom", would say ENU


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("msgtype", [msgdefs.POSE_STAMPED, msgdefs.POSE_COV_STAMPED])
@pytest.mark.parametrize("frame_id", ["map_ned", "map"])
def test_pose_truth_in_ned_and_its_enu_twin(bag: Make, fmt: str, msgtype: str, frame_id: str) -> None:
    b = bag(fmt)
    if frame_id == "map_ned":
        pose = b.pose((NORTH, EAST, DEPTH), HEADING)
    else:  # REP-103: x east, y north, z up, yaw counter-clockwise from east
        pose = b.pose((EAST, NORTH, -DEPTH), math.pi / 2 - HEADING)
    head = b.header(T0 * NS, frame_id)
    if msgtype == msgdefs.POSE_STAMPED:
        msg = b.t[msgtype](header=head, pose=pose)
    else:
        cov = b.t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36))
        msg = b.t[msgtype](header=head, pose=cov)
    b.put("/robot1/vicon/pose", msgtype, T0 * NS, msg)
    records, report = _read(b, VehicleTopics("robot1", truth="/robot1/vicon/pose"))
    (g,) = records
    assert isinstance(g, GroundTruth)
    assert (g.north, g.east, g.depth) == (NORTH, EAST, DEPTH)
    assert g.heading == pytest.approx(HEADING, abs=QUATERNION_TOL)
    assert report.frames == {"/robot1/vicon/pose": "ned" if frame_id == "map_ned" else "enu"}


def _twist(b: _Bag, msgtype: str, ns: int, frame_id: str, lin: tuple[float, float, float], yaw_rate: float) -> Any:
    twist = b.t["geometry_msgs/msg/Twist"](linear=b.vec(*lin), angular=b.vec(0.0, 0.0, yaw_rate))
    if msgtype == msgdefs.TWIST_COV_STAMPED:
        twist = b.t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36))
    return b.t[msgtype](header=b.header(ns, frame_id), twist=twist)


STEPS = 6  # samples 1 s apart


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("msgtype", [msgdefs.TWIST_STAMPED, msgdefs.TWIST_COV_STAMPED])
@pytest.mark.parametrize("axes", ["frd", "flu"])
def test_a_straight_run_of_twists_integrates_exactly(bag: Make, fmt: str, msgtype: str, axes: str) -> None:
    # Surge speeding up linearly (1 + 0.5 t), a constant crab to starboard and a constant descent:
    # the trapezoid rule is exact for a linear velocity, so the track is the integral in closed form.
    b = bag(fmt)
    for k in range(STEPS):
        surge, sway, heave = 1.0 + 0.5 * k, 0.25, 0.1
        lin = (surge, sway, heave) if axes == "frd" else (surge, -sway, -heave)  # FLU: y left, z up
        b.put("/auv/dvl/twist", msgtype, (T0 + k) * NS, _twist(b, msgtype, (T0 + k) * NS, "base_link", lin, 0.0))
    # The vehicle's setting says FRD; "base_link" alone is REP-103's FLU.
    frame: FrameChoice = "ned" if axes == "frd" else "auto"
    records, report = _read(b, VehicleTopics("auv", dr="/auv/dvl/twist", frame=frame))
    assert report.frames == {"/auv/dvl/twist": "ned" if axes == "frd" else "enu"}
    assert len(records) == STEPS
    tol = float_tolerance(STEPS**2, 6 * STEPS)  # six rounded operations a step on values up to the distance run
    for k, s in enumerate(records):
        assert isinstance(s, NavSample)
        assert s.t == T0 + k
        assert s.north == pytest.approx(k + 0.25 * k * k, abs=tol)
        assert s.east == pytest.approx(0.25 * k, abs=tol)
        assert s.depth == pytest.approx(0.1 * k, abs=tol)
        assert s.heading == 0.0
        assert s.speed == pytest.approx(math.hypot(1.0 + 0.5 * k, 0.25), abs=float_tolerance(STEPS, 1))


@pytest.mark.parametrize("axes", ["frd", "flu"])
def test_the_heading_of_twists_is_the_integrated_yaw_rate(bag: Make, axes: str) -> None:
    # A yaw rate rising linearly (0.1 + 0.05 t rad/s, clockwise from above): the heading is its exact
    # integral, 0.1 t + 0.025 t^2, wrapped; in FLU a clockwise turn is a negative angular.z.
    b = bag("mcap")
    for k in range(STEPS):
        rate = 0.1 + 0.05 * k
        b.put("/auv/twist", msgdefs.TWIST_STAMPED, (T0 + k) * NS,
              _twist(b, msgdefs.TWIST_STAMPED, (T0 + k) * NS, "base_link_ned" if axes == "frd" else "base_link",
                     (0.0, 0.0, 0.0), rate if axes == "frd" else -rate))  # fmt: skip
    records, report = _read(b, VehicleTopics("auv", dr="/auv/twist"))
    for k, s in enumerate(records):
        exact = 0.1 * k + 0.025 * k * k
        assert math.remainder(s.heading - exact, 2 * math.pi) == pytest.approx(
            0.0, abs=float_tolerance(2 * math.pi, 4 * STEPS)
        )
        assert (s.north, s.east) == (0.0, 0.0)
    assert report.frames == {"/auv/twist": "ned" if axes == "frd" else "enu"}


def test_a_turn_of_twists_is_second_order_accurate(bag: Make) -> None:
    # A steady turn, surge u and yaw rate r: the exact track is an arc, N = sin(r t) / r, E = (1 - cos(r t)) / r.
    # The heading is exact (its rate is constant), so the error is the trapezoid rule's on u cos(h(t)) and
    # u sin(h(t)): at most dt^3 / 12 max|f''| = u r^2 dt^3 / 12 a step, u r^2 dt^2 T / 12 over the run.
    u, r, dt, n = 1.0, 0.1, 0.1, 100
    t0 = 1000  # a small epoch, so the stamps' own rounding (ulp(t0) a step) stays far below that bound
    b = bag("mcap")
    for k in range(n + 1):
        ns = t0 * NS + k * round(dt * NS)
        b.put("/auv/twist", msgdefs.TWIST_STAMPED, ns,
              _twist(b, msgdefs.TWIST_STAMPED, ns, "base_link_ned", (u, 0.0, 0.0), r))  # fmt: skip
    records, _report = _read(b, VehicleTopics("auv", dr="/auv/twist"))
    assert len(records) == n + 1
    bound = u * r**2 * dt**2 * (n * dt) / 12 + float_tolerance(n * dt * u, 12 * n)
    for s in records:
        t = s.t - t0
        assert s.north == pytest.approx(math.sin(r * t) / r, abs=bound)
        assert s.east == pytest.approx((1 - math.cos(r * t)) / r, abs=bound)


def test_a_twist_stamped_backwards_is_rejected_and_a_long_gap_is_a_warning(
    bag: Make, caplog: pytest.LogCaptureFixture
) -> None:
    b = bag("bag")
    stamps = [T0, T0 + 1, T0 + 0.5, T0 + 1 + 2 * GAP_WARN_S]  # the third goes back in time
    for i, t in enumerate(stamps):
        ns = round(t * NS)
        b.put(
            "/auv/twist",
            msgdefs.TWIST_STAMPED,
            (T0 + i) * NS,
            _twist(b, msgdefs.TWIST_STAMPED, ns, "base_link", (1.0, 0.0, 0.0), 0.0),
        )
    with caplog.at_level(logging.WARNING):
        records, report = _read(b, VehicleTopics("auv", dr="/auv/twist"))
    assert [s.t for s in records] == [T0, T0 + 1, T0 + 1 + 2 * GAP_WARN_S]
    assert report.rejected == {"/auv/twist": {"invalid": 1}}
    assert records[-1].north == pytest.approx(1 + 2 * GAP_WARN_S, abs=float_tolerance(2 * GAP_WARN_S, 6))
    assert any("without a twist" in r.getMessage() and "/auv/twist" in r.getMessage() for r in caplog.records)


def test_a_twist_with_a_stamp_no_bag_holds_does_not_strand_the_track(bag: Make) -> None:
    b = bag("bag")  # a clock fault: a stamp before 1970, outside the [0, 2**31) s every bag time must be in
    for i, t in enumerate([T0, -1, T0 + 1, T0 + 2]):
        b.put("/auv/twist", msgdefs.TWIST_STAMPED, (T0 + i) * NS,
              _twist(b, msgdefs.TWIST_STAMPED, t * NS, "base_link", (1.0, 0.0, 0.0), 0.0))  # fmt: skip
    records, report = _read(b, VehicleTopics("auv", dr="/auv/twist"))
    assert [(s.t, s.north) for s in records] == [(T0, 0.0), (T0 + 1, 1.0), (T0 + 2, 2.0)]
    assert report.rejected == {"/auv/twist": {"bad_stamp": 1}}


def test_a_navsts_with_a_nan_position_is_rejected_not_fatal(bag: Make) -> None:
    b = bag("mcap")
    b.put("/nav", msgdefs.AUV_NAVSTS, T0 * NS, b.navsts(msgdefs.AUV_NAVSTS, T0 * NS, math.nan, EAST, DEPTH, 0.0))
    b.put(
        "/nav", msgdefs.AUV_NAVSTS, (T0 + 1) * NS, b.navsts(msgdefs.AUV_NAVSTS, (T0 + 1) * NS, NORTH, EAST, DEPTH, 0.0)
    )
    records, report = _read(b, VehicleTopics("auv", dr="/nav"))
    assert [r.t for r in records] == [T0 + 1]
    assert report.rejected == {"/nav": {"invalid": 1}}


def test_an_unsupported_type_on_a_mapped_topic_names_the_topic_its_type_and_the_supported_ones(bag: Make) -> None:
    b = bag("mcap")
    b.put("/robot1/pose", msgdefs.POSE_STAMPED, T0 * NS,
          b.t[msgdefs.POSE_STAMPED](header=b.header(T0 * NS, "map"), pose=b.pose((0.0, 0.0, 0.0), 0.0)))  # fmt: skip
    b.close()
    tmap = TopicMap(vehicles=(VehicleTopics("robot1", dr="/robot1/pose"),))  # PoseStamped is truth, not DR
    with pytest.raises(BagError, match=r"^[^\n]*/robot1/pose is geometry_msgs/msg/PoseStamped, but the map's "
                       r"vehicles\.robot1\.dr needs one of nav_msgs/msg/Odometry, auv_msgs/msg/NavSts, [^\n]*"
                       r"geometry_msgs/msg/TwistStamped[^\n]*$"):  # fmt: skip
        read_log(b.path, tmap)


def _one_navsts(bag: Make, fmt: str, msgtype: str) -> Path:
    """A bag holding one NavSts message on ``/nav``."""
    b = bag(fmt)
    b.put("/nav", msgtype, T0 * NS, b.navsts(msgtype, T0 * NS, NORTH, EAST, DEPTH, 0.0))
    b.close()
    return b.path


def test_an_enu_setting_on_a_ned_by_definition_type_is_refused(bag: Make) -> None:
    path = _one_navsts(bag, "bag", msgdefs.COLA2_NAVSTS)
    with pytest.raises(BagError, match=r"vehicles\.auv\.frame is 'enu', but /nav is cola2_msgs/msg/NavSts, which is "
                       r"NED by definition; set frame = 'auto'"):  # fmt: skip
        read_log(path, TopicMap(vehicles=(VehicleTopics("auv", dr="/nav", frame="enu"),)))


def _odometry(b: _Bag, ns: int, frame_id: str, lin: tuple[float, float, float], yaw_rate: float) -> Any:
    t = b.t
    twist = t["geometry_msgs/msg/Twist"](linear=b.vec(*lin), angular=b.vec(0.0, 0.0, yaw_rate))
    return t[msgdefs.ODOMETRY](
        header=b.header(ns, frame_id),
        child_frame_id="base_link",
        # A DVL-only odometry whose pose stays at the origin: only its twist is worth reading.
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=b.pose((0.0, 0.0, 0.0), 0.0), covariance=np.zeros(36)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("frame_id", ["odom_ned", "odom"])
def test_an_odometry_read_for_its_twist_integrates_it_in_the_poses_convention(
    bag: Make, fmt: str, frame_id: str
) -> None:
    # NED world pairs with FRD body axes, REP-103's ENU with FLU: the same run either way.
    b = bag(fmt)
    for k in range(STEPS):
        surge, sway, heave = 1.0 + 0.5 * k, 0.25, 0.1
        lin = (surge, sway, heave) if frame_id == "odom_ned" else (surge, -sway, -heave)
        b.put("/auv/dvl/odom", msgdefs.ODOMETRY, (T0 + k) * NS, _odometry(b, (T0 + k) * NS, frame_id, lin, 0.0))
    records, report = _read(b, VehicleTopics("auv", dr="/auv/dvl/odom", dr_from="twist"))
    tol = float_tolerance(STEPS**2, 6 * STEPS)  # as for a straight run of TwistStamped
    for k, s in enumerate(records):
        assert isinstance(s, NavSample)
        assert (s.north, s.east, s.depth) == pytest.approx((k + 0.25 * k * k, 0.25 * k, 0.1 * k), abs=tol)
    assert len(records) == STEPS
    assert report.frames == {"/auv/dvl/odom": "ned" if frame_id == "odom_ned" else "enu"}


def test_dr_from_twist_round_trips_through_toml_and_needs_a_dr_topic() -> None:
    tmap = TopicMap(vehicles=(VehicleTopics("auv", dr="/auv/dvl/odom", dr_from="twist"),))
    assert topic_map_from_mapping(parse_toml(tmap.to_toml(), "map")) == tmap
    assert "dr_from" not in TopicMap(vehicles=(VehicleTopics("auv", dr="/a"),)).to_toml()  # the default is unwritten
    with pytest.raises(ConfigError, match=r"^vehicles\.auv\.dr_from='twist' needs a 'dr' topic to integrate$"):
        VehicleTopics("auv", truth="/t", dr_from="twist")


def test_dr_from_twist_on_a_type_that_carries_its_position_is_refused(bag: Make) -> None:
    path = _one_navsts(bag, "mcap", msgdefs.AUV_NAVSTS)
    with pytest.raises(BagError, match=r"vehicles\.auv\.dr_from is 'twist', but /nav is auv_msgs/msg/NavSts, which "
                       r"carries its own position; remove dr_from"):  # fmt: skip
        read_log(path, TopicMap(vehicles=(VehicleTopics("auv", dr="/nav", dr_from="twist"),)))

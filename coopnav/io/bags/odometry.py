"""A vehicle's DR and ground truth as ``nav_msgs/msg/Odometry``, in NED or ENU.

coopnav works in NED: ``x`` north, ``y`` east, ``z`` down (depth), heading
measured from north toward east, body axes forward-right-down (FRD). ROS's
REP-103/105 default is ENU: ``x`` east, ``y`` north, ``z`` up, yaw measured
from east counter-clockwise, body axes forward-left-up (FLU). So, with the ENU
origin at the sea surface:

* NED: ``(x, y, z) = (north, east, depth)``, yaw = heading;
* ENU: ``(x, y, z) = (east, north, -depth)``, yaw = pi/2 - heading.

Which one a message uses is read from its ``header.frame_id``: ``"ned"`` or a
name ending in ``_ned`` (``odom_ned``, ``map_ned``) is NED, anything else is
ENU as REP-103 says; a topic map may override it per vehicle. coopnav writes
NED (``odom_ned`` for DR, ``map_ned`` for truth). Yaw is the ZYX (Tait-Bryan)
yaw of the pose's quaternion, the same formula in both conventions, so roll
and pitch do not leak into it. Speed is the body-frame horizontal speed of
``twist.twist.linear`` (coopnav writes it to ``x``); depth rate is ignored.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from coopnav.frames import wrap_scalar
from coopnav.io.bags.stamps import header
from coopnav.messages import GroundTruth, NavSample

Frame = Literal["ned", "enu"]
FrameChoice = Literal["auto", "ned", "enu"]
DR_FRAME_ID = "odom_ned"
TRUTH_FRAME_ID = "map_ned"
# A quaternion this close to zero has no orientation (unit ones have norm^2 = 1).
_MIN_NORM2 = 1e-12
_COVARIANCE_SIZE = 36  # 6x6 row-major, as nav_msgs/Odometry defines it


def detect_frame(frame_id: str, choice: FrameChoice = "auto") -> Frame:
    """The convention a pose is in.

    Args:
        frame_id: The message's ``header.frame_id``.
        choice: ``"ned"`` or ``"enu"`` to override, ``"auto"`` to decide from the name.

    Returns:
        ``"ned"`` or ``"enu"``.
    """
    if choice != "auto":
        return choice
    name = frame_id.strip().strip("/").rsplit("/", 1)[-1].lower()
    return "ned" if name == "ned" or name.endswith("_ned") else "enu"


def heading_to_quaternion(heading: float, frame: Frame) -> tuple[float, float, float, float]:
    """A level vehicle's orientation.

    Args:
        heading: Heading (rad from north toward east).
        frame: The convention to express it in.

    Returns:
        ``(x, y, z, w)``.
    """
    yaw = heading if frame == "ned" else math.pi / 2 - heading
    return 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)


def quaternion_to_heading(x: float, y: float, z: float, w: float, frame: Frame) -> float:
    """Heading from an orientation quaternion.

    Args:
        x: Quaternion ``x``.
        y: Quaternion ``y``.
        z: Quaternion ``z``.
        w: Quaternion ``w``.
        frame: The convention the quaternion is in.

    Returns:
        Heading (rad from north toward east, in ``[-pi, pi)``); NaN for a zero
        or non-finite quaternion, which the record's validation then rejects.
    """
    if not (x * x + y * y + z * z + w * w > _MIN_NORM2):  # also catches NaN
        return math.nan
    # The ZYX yaw, written so that a quaternion that is not quite unit still gives the right angle.
    yaw = math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)
    return wrap_scalar(yaw if frame == "ned" else math.pi / 2 - yaw)


def position_to_ros(north: float, east: float, depth: float, frame: Frame) -> tuple[float, float, float]:
    """NED position and depth to a pose position.

    Args:
        north: North (m).
        east: East (m).
        depth: Depth (m, positive down).
        frame: The convention.

    Returns:
        ``(x, y, z)``.
    """
    return (north, east, depth) if frame == "ned" else (east, north, -depth)


def position_from_ros(x: float, y: float, z: float, frame: Frame) -> tuple[float, float, float]:
    """A pose position to NED position and depth.

    Args:
        x: Pose ``x`` (m).
        y: Pose ``y`` (m).
        z: Pose ``z`` (m).
        frame: The convention.

    Returns:
        ``(north, east, depth)``.
    """
    return (x, y, z) if frame == "ned" else (y, x, -z)


def odometry(types: dict[str, Any], ns: int, record: NavSample | GroundTruth, child_frame_id: str) -> Any:
    """A coopnav DR sample or truth pose as an NED ``Odometry`` message.

    Args:
        types: The typestore's ``types``.
        ns: Stamp (ns).
        record: The sample.
        child_frame_id: The vehicle's body frame name.

    Returns:
        The message.
    """
    truth = isinstance(record, GroundTruth)
    px, py, pz = position_to_ros(record.north, record.east, record.depth, "ned")
    qx, qy, qz, qw = heading_to_quaternion(record.heading, "ned")
    speed = record.speed if isinstance(record, NavSample) else 0.0
    pose = types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=px, y=py, z=pz),
        orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )
    vector = types["geometry_msgs/msg/Vector3"]
    twist = types["geometry_msgs/msg/Twist"](linear=vector(x=speed, y=0.0, z=0.0), angular=vector(x=0.0, y=0.0, z=0.0))
    return types["nav_msgs/msg/Odometry"](
        header=header(types, ns, TRUTH_FRAME_ID if truth else DR_FRAME_ID),
        child_frame_id=child_frame_id,
        pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(_COVARIANCE_SIZE)),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(_COVARIANCE_SIZE)),
    )


def from_odometry(msg: Any, t: float, vehicle: str, frame: Frame, truth: bool) -> NavSample | GroundTruth:
    """An ``Odometry`` message as a coopnav DR sample or truth pose.

    Args:
        msg: The message.
        t: Its time (s).
        vehicle: The vehicle it belongs to.
        frame: The convention it is in (see :func:`detect_frame`).
        truth: ``True`` for ground truth, ``False`` for the vehicle's own DR.

    Returns:
        The record.

    Raises:
        MessageError: If a value is not finite (a record coopnav cannot use).
    """
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    north, east, depth = position_from_ros(float(p.x), float(p.y), float(p.z), frame)
    heading = quaternion_to_heading(float(q.x), float(q.y), float(q.z), float(q.w), frame)
    if truth:
        return GroundTruth(t, vehicle, north, east, depth, heading)
    v = msg.twist.twist.linear
    return NavSample(t, vehicle, north, east, depth, heading, math.hypot(float(v.x), float(v.y)))

"""The message types a vehicle's DR and truth topics may have, and how each becomes a record.

The reader picks the conversion by the connection's message type, so a topic
map names topics only. Frames:

======================================  =====  ==========================================
type                                    role   frame
======================================  =====  ==========================================
``nav_msgs/msg/Odometry``               both   ``header.frame_id`` (REP-103 ENU unless ``*_ned``)
``geometry_msgs/msg/PoseStamped``       truth  ``header.frame_id``, as Odometry
``geometry_msgs/msg/PoseWithCovarianceStamped``  truth  ``header.frame_id``, as Odometry
``auv_msgs/msg/NavSts``                 DR     NED by definition
``cola2_msgs/msg/NavSts``               DR     NED by definition
``ds_nav_msgs/msg/NavState``            DR     NED by definition
``geometry_msgs/msg/TwistStamped``      DR     body FRD if ``*_ned``, else FLU; integrated
``geometry_msgs/msg/TwistWithCovarianceStamped``  DR  as TwistStamped
======================================  =====  ==========================================

An ``Odometry`` DR topic is read for its pose; with the vehicle's
``dr_from = "twist"`` its ``twist.twist`` is integrated instead, like a
``TwistStamped`` (for a DVL-only odometry whose pose is unusable). Its body axes
follow the pose's convention (``header.frame_id`` or ``frame``): REP-105 pairs
an ENU world with FLU body axes and an NED one with FRD.

A vehicle's ``frame`` setting overrides ``header.frame_id`` for the types that
carry one; for the NED-by-definition types only ``"auto"`` or ``"ned"`` make
sense, and the reader refuses ``"enu"`` with them.

* ``NavSts`` (both variants): ``position`` is north/east/depth from the
  message's ``origin``; ``orientation.yaw`` is the heading (clockwise from
  north, looking down); the speed is the horizontal body speed
  ``hypot(body_velocity.x, body_velocity.y)``.
* ``NavState``: ``northing``, ``easting``, ``down`` and ``heading`` (radians,
  as ds_msgs' SI units throughout; the ``.msg`` states no unit), speed
  ``hypot(surge_u, sway_v)``; the ``orientation`` quaternion is not read, as
  ``heading`` says the same without a convention to guess.
* Twists: :mod:`coopnav.io.bags.twist`.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from coopnav.frames import wrap_scalar
from coopnav.io.bags import msgdefs
from coopnav.io.bags.odometry import Frame, from_odometry, position_from_ros, quaternion_to_heading
from coopnav.io.bags.twist import TwistIntegrator, body_rates
from coopnav.io.screen import Rejection
from coopnav.messages import GroundTruth, NavSample

#: Types a vehicle's ``dr`` topic may have (the first is the one coopnav writes).
DR_TYPES: tuple[str, ...] = (
    msgdefs.ODOMETRY,
    msgdefs.AUV_NAVSTS,
    msgdefs.COLA2_NAVSTS,
    msgdefs.DS_NAVSTATE,
    msgdefs.TWIST_STAMPED,
    msgdefs.TWIST_COV_STAMPED,
)
#: Types a vehicle's ``truth`` topic may have (the first is the one coopnav writes).
TRUTH_TYPES: tuple[str, ...] = (msgdefs.ODOMETRY, msgdefs.POSE_STAMPED, msgdefs.POSE_COV_STAMPED)
#: Types that are NED whatever their ``header.frame_id`` says.
NED_TYPES: frozenset[str] = frozenset({msgdefs.AUV_NAVSTS, msgdefs.COLA2_NAVSTS, msgdefs.DS_NAVSTATE})
#: What an ``Odometry`` DR topic is read for: its pose, or its twist integrated.
DrFrom = Literal["pose", "twist"]
#: Types whose samples are integrated, one :class:`~coopnav.io.bags.twist.TwistIntegrator` a topic.
INTEGRATED_TYPES: frozenset[str] = frozenset({msgdefs.TWIST_STAMPED, msgdefs.TWIST_COV_STAMPED})


def integrates(msgtype: str, truth: bool, dr_from: DrFrom) -> bool:
    """Whether a topic's messages are integrated (one integrator for the topic).

    Args:
        msgtype: The topic's type.
        truth: ``True`` for a truth topic (never integrated).
        dr_from: The vehicle's ``dr_from`` setting.

    Returns:
        ``True`` for a twist type, or an ``Odometry`` DR topic read for its twist.
    """
    if truth:
        return False
    return msgtype in INTEGRATED_TYPES or (msgtype == msgdefs.ODOMETRY and dr_from == "twist")


def _pose_truth(pose: Any, t: float, vehicle: str, frame: Frame) -> GroundTruth:
    p, q = pose.position, pose.orientation
    north, east, depth = position_from_ros(float(p.x), float(p.y), float(p.z), frame)
    heading = quaternion_to_heading(float(q.x), float(q.y), float(q.z), float(q.w), frame)
    return GroundTruth(t, vehicle, north, east, depth, heading)


def _navsts(msg: Any, t: float, vehicle: str) -> NavSample:
    p, v = msg.position, msg.body_velocity
    heading = wrap_scalar(float(msg.orientation.yaw))
    speed = math.hypot(float(v.x), float(v.y))
    return NavSample(t, vehicle, float(p.north), float(p.east), float(p.depth), heading, speed)


def _navstate(msg: Any, t: float, vehicle: str) -> NavSample:
    heading = wrap_scalar(float(msg.heading))
    speed = math.hypot(float(msg.surge_u), float(msg.sway_v))
    return NavSample(t, vehicle, float(msg.northing), float(msg.easting), float(msg.down), heading, speed)


def nav_record(
    msgtype: str, msg: Any, t: float, vehicle: str, frame: Frame, truth: bool, integrator: TwistIntegrator | None
) -> NavSample | GroundTruth | Rejection:
    """One DR or truth message as a coopnav record.

    Args:
        msgtype: The connection's type (one of :data:`DR_TYPES` or :data:`TRUTH_TYPES`,
            which the reader has checked).
        msg: The message.
        t: Its time (s).
        vehicle: The vehicle it belongs to.
        frame: The convention (``"ned"`` for the :data:`NED_TYPES`).
        truth: ``True`` for a truth topic.
        integrator: The topic's integrator, if it :func:`integrates`.

    Returns:
        The record, or why a twist cannot extend its track.

    Raises:
        MessageError: If a value is not finite (a record coopnav cannot use).
        KeyError: If ``msgtype`` is none of the supported types.
    """
    if integrator is not None:
        twist = msg.twist if msgtype == msgdefs.TWIST_STAMPED else msg.twist.twist  # Odometry, TwistWithCovariance
        return integrator.add(t, body_rates(twist, frame))
    if msgtype == msgdefs.ODOMETRY:
        return from_odometry(msg, t, vehicle, frame, truth)
    if msgtype == msgdefs.POSE_STAMPED:
        return _pose_truth(msg.pose, t, vehicle, frame)
    if msgtype == msgdefs.POSE_COV_STAMPED:
        return _pose_truth(msg.pose.pose, t, vehicle, frame)
    if msgtype in (msgdefs.AUV_NAVSTS, msgdefs.COLA2_NAVSTS):
        return _navsts(msg, t, vehicle)
    if msgtype == msgdefs.DS_NAVSTATE:
        return _navstate(msg, t, vehicle)
    raise KeyError(msgtype)  # also a twist type without its integrator, which the reader always makes

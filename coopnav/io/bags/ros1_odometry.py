"""A coopnav DR or truth sample as the bytes of a ROS1 ``nav_msgs/Odometry``, packed in one call.

What :func:`coopnav.io.bags.odometry.odometry` builds and rosbags' ``serialize_ros1``
encodes, without making the message objects: a long log's bag is written
per sample, and the objects and their generic serialiser cost ~0.25 ms a
sample (a 15-minute 10 Hz track's full bag: 4 s), the packing a few
microseconds. The layout is ROS1's (little-endian, strings as a ``uint32``
length and the bytes): the header (``seq``, stamp seconds and nanoseconds,
``frame_id``), ``child_frame_id``, the pose (position, orientation quaternion),
its 6x6 covariance, the twist (linear, angular) and its covariance, the
covariances zero and the vehicle level (see :mod:`coopnav.io.bags.odometry`).
``tests/coopnav_io/bags`` checks the bytes against rosbags' own.
"""

from __future__ import annotations

import functools
import struct

from coopnav.io.bags.odometry import heading_to_quaternion, position_to_ros
from coopnav.io.bags.stamps import NS_PER_S
from coopnav.messages import GroundTruth, NavSample

_COVARIANCE = (0.0,) * 36


@functools.lru_cache(maxsize=64)
def _layout(frame_id: bytes, child_frame_id: bytes) -> struct.Struct:
    """The message's fixed layout for one pair of frame names (one per topic)."""
    return struct.Struct(f"<3II{len(frame_id)}sI{len(child_frame_id)}s7d36d6d36d")


def odometry_ros1(seq: int, ns: int, record: NavSample | GroundTruth, frame_id: str, child_frame_id: str) -> bytes:
    """The serialised NED ``Odometry`` of a sample.

    Args:
        seq: ``header.seq``.
        ns: Stamp (ns, non-negative).
        record: The sample (a truth pose has zero speed).
        frame_id: ``header.frame_id``.
        child_frame_id: The vehicle's body frame.

    Returns:
        The bytes, as rosbags would serialise the message.
    """
    frame, child = frame_id.encode(), child_frame_id.encode()
    sec, nanosec = divmod(ns, NS_PER_S)
    x, y, z = position_to_ros(record.north, record.east, record.depth, "ned")
    qx, qy, qz, qw = heading_to_quaternion(record.heading, "ned")
    speed = record.speed if isinstance(record, NavSample) else 0.0
    return _layout(frame, child).pack(
        seq, sec, nanosec, len(frame), frame, len(child), child, x, y, z, qx, qy, qz, qw, *_COVARIANCE,
        speed, 0.0, 0.0, 0.0, 0.0, 0.0, *_COVARIANCE,
    )  # fmt: skip

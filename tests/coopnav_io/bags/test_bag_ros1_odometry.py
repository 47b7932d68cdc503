"""coopnav.io.bags.ros1_odometry packs the bytes rosbags serialises for the same Odometry message."""

from __future__ import annotations

import math

import pytest

from coopnav.io.bags import msgdefs
from coopnav.io.bags.odometry import DR_FRAME_ID, TRUTH_FRAME_ID, odometry
from coopnav.io.bags.ros1_odometry import odometry_ros1
from coopnav.io.bags.stamps import to_ns
from coopnav.messages import GroundTruth, NavSample

SAMPLES = [
    NavSample(12.25, "lv", 100.5, -3.25, 10.0, 0.3, 1.5),
    NavSample(1.7e9 + 0.123456789, "auv 7", -1e6, 2e6, 0.0, -math.pi, 0.0),
    NavSample(0.0, "fv", 0.0, -0.0, 5000.0, math.pi - 1e-12, 3.0),
    GroundTruth(86_400.5, "fv", 1234.5678, -98.7654, 20.0, 2.5),
]


@pytest.mark.parametrize("seq", [0, 7, 2**32 - 1])
@pytest.mark.parametrize("record", SAMPLES)
def test_the_bytes_are_rosbags_own(record: NavSample | GroundTruth, seq: int) -> None:
    store = msgdefs.typestore(True)
    ns = to_ns(record.t)
    child = f"{record.vehicle}/base_link_frd"
    msg = odometry(store.types, ns, record, child)
    msg.header.seq = seq
    expected = bytes(store.serialize_ros1(msg, msgdefs.ODOMETRY))
    frame = TRUTH_FRAME_ID if isinstance(record, GroundTruth) else DR_FRAME_ID
    assert odometry_ros1(seq, ns, record, frame, child) == expected

"""coopnav.io.bags.odometry: NED and ENU poses, quaternion <-> heading."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from coopnav.io.bags.odometry import (
    Frame,
    FrameChoice,
    detect_frame,
    heading_to_quaternion,
    position_from_ros,
    position_to_ros,
    quaternion_to_heading,
)

#: A heading through a quaternion and back: sin, cos, the products and atan2 each round to about
#: an ulp, on angles up to pi (test_bag_roundtrip measured 2.5 ulps at worst over 1e5 headings).
TOL = 4 * math.ulp(math.pi)


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Intrinsic ZYX (yaw, pitch, roll) as (x, y, z, w), from scipy as an independent reference."""
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    return float(x), float(y), float(z), float(w)


@pytest.mark.parametrize(
    ("frame_id", "choice", "frame"),
    [
        ("odom_ned", "auto", "ned"),
        ("map_ned", "auto", "ned"),
        ("NED", "auto", "ned"),
        ("/auv1/odom_ned", "auto", "ned"),
        ("odom", "auto", "enu"),
        ("map", "auto", "enu"),
        ("", "auto", "enu"),
        ("ned_origin", "auto", "enu"),  # only a name that ends in _ned says NED
        ("odom", "ned", "ned"),
        ("odom_ned", "enu", "enu"),
    ],
)
def test_the_frame_comes_from_the_frame_id_unless_overridden(frame_id: str, choice: FrameChoice, frame: Frame) -> None:
    assert detect_frame(frame_id, choice) == frame


@pytest.mark.parametrize(
    ("heading", "enu_yaw"),
    [
        (0.0, math.pi / 2),
        (math.pi / 2, 0.0),
        (math.pi, -math.pi / 2),
        (-math.pi / 2, math.pi),
        (math.pi / 6, math.pi / 3),
    ],
)
def test_enu_yaw_is_a_quarter_turn_minus_the_heading(heading: float, enu_yaw: float) -> None:
    # North (heading 0) is ENU yaw +90 deg; east (heading 90 deg) is ENU yaw 0.
    x, y, z, w = heading_to_quaternion(heading, "enu")
    assert (x, y) == (0.0, 0.0)
    assert math.remainder(2 * math.atan2(z, w) - enu_yaw, 2 * math.pi) == pytest.approx(0.0, abs=TOL)
    assert quaternion_to_heading(*quaternion_from_rpy(0.0, 0.0, enu_yaw), "enu") == pytest.approx(
        math.remainder(heading, 2 * math.pi) if heading < math.pi else -math.pi, abs=TOL
    )


@pytest.mark.parametrize("frame", ["ned", "enu"])
def test_heading_survives_the_quaternion_within_a_few_ulps_wrapped(frame: Frame) -> None:
    rng = np.random.default_rng(11)
    for heading in rng.uniform(-3 * math.pi, 3 * math.pi, 2000):
        back = quaternion_to_heading(*heading_to_quaternion(float(heading), frame), frame)
        assert -math.pi <= back < math.pi
        assert abs(math.remainder(back - float(heading), 2 * math.pi)) <= TOL


@pytest.mark.parametrize("frame", ["ned", "enu"])
def test_roll_and_pitch_do_not_leak_into_the_heading(frame: Frame) -> None:
    yaw = 0.7
    for roll, pitch in [(0.3, 0.0), (0.0, -0.4), (0.2, 0.35), (-1.0, 1.2)]:
        q = quaternion_from_rpy(roll, pitch, yaw)
        want = yaw if frame == "ned" else math.pi / 2 - yaw
        assert quaternion_to_heading(*q, frame) == pytest.approx(want, abs=1e-12)


def test_a_quaternion_that_is_not_unit_gives_the_same_heading() -> None:
    q = quaternion_from_rpy(0.1, 0.2, 1.1)
    x, y, z, w = (3.0 * c for c in q)
    assert quaternion_to_heading(x, y, z, w, "ned") == pytest.approx(1.1, abs=1e-12)


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0, 0.0), (float("nan"), 0.0, 0.0, 1.0), (1e-9, 0.0, 0.0, 0.0)])
def test_a_zero_or_nan_quaternion_has_no_heading(q: tuple[float, float, float, float]) -> None:
    assert math.isnan(quaternion_to_heading(*q, "ned"))


def test_positions_swap_axes_and_flip_depth_in_enu() -> None:
    assert position_to_ros(120.0, -35.0, 12.0, "ned") == (120.0, -35.0, 12.0)
    assert position_to_ros(120.0, -35.0, 12.0, "enu") == (-35.0, 120.0, -12.0)
    assert position_from_ros(-35.0, 120.0, -12.0, "enu") == (120.0, -35.0, 12.0)
    assert position_from_ros(*position_to_ros(1.5, 2.5, 3.5, "enu"), "enu") == (1.5, 2.5, 3.5)

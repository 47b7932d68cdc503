"""Tests for coopnav.planner.loiter: Appendix C's lost-comms box."""

from __future__ import annotations

import pytest

from coopnav.errors import ConfigError
from coopnav.planner import LOITER_HALF_WIDTH_M, LOITER_SPEED_MPS, loiter_box, next_loiter_point


def test_appendix_c_constants() -> None:
    assert LOITER_HALF_WIDTH_M == 10.0
    assert LOITER_SPEED_MPS == 1.543


def test_box_corners_clockwise_from_north_east() -> None:
    box = loiter_box((100.0, -50.0))
    assert box == ((110.0, -40.0), (90.0, -40.0), (90.0, -60.0), (110.0, -60.0))


def test_box_custom_half_width() -> None:
    assert loiter_box((0.0, 0.0), half_width_m=2.5) == ((2.5, 2.5), (-2.5, 2.5), (-2.5, -2.5), (2.5, -2.5))


def test_box_rejects_non_positive_half_width() -> None:
    with pytest.raises(ConfigError, match=r"half_width_m=0\.0 m must be > 0"):
        loiter_box((0.0, 0.0), half_width_m=0.0)


def test_index_holds_until_arrival_then_cycles() -> None:
    box = loiter_box((0.0, 0.0))
    assert next_loiter_point(box, (0.0, 0.0), 2.0, 0) == 0  # 14 m away: keep going
    assert next_loiter_point(box, (9.0, 9.0), 2.0, 0) == 1  # within 2 m of NE
    assert next_loiter_point(box, (-10.0, 7.0), 2.0, 1) == 1  # 3 m short of SE
    assert next_loiter_point(box, (-8.0, 10.0), 2.0, 1) == 2  # exactly on the radius
    assert next_loiter_point(box, (-10.0, -10.0), 2.0, 2) == 3
    assert next_loiter_point(box, (10.0, -10.0), 2.0, 3) == 0  # wraps after NW


def test_full_circuit_visits_every_corner_in_order() -> None:
    box = loiter_box((5.0, 5.0))
    index, visited = 0, []
    for _ in range(8):
        visited.append(index)
        index = next_loiter_point(box, box[index], 1.0, index)
    assert visited == [0, 1, 2, 3, 0, 1, 2, 3]


@pytest.mark.parametrize(
    ("radius", "index", "pattern"),
    [
        (0.0, 0, r"arrival_radius_m=0\.0 m must be > 0"),
        (1.0, -1, r"current_index=-1 must be an integer >= 0"),
        (1.0, 4, r"current_index=4 is outside the box's 4 points"),
    ],
)
def test_next_point_rejects_bad_arguments(radius: float, index: int, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        next_loiter_point(loiter_box((0.0, 0.0)), (0.0, 0.0), radius, index)


def test_next_point_rejects_empty_box() -> None:
    with pytest.raises(ConfigError, match="box is empty"):
        next_loiter_point((), (0.0, 0.0), 1.0, 0)

"""Dead reckoning forward."""

from __future__ import annotations

import math

import pytest

from coopnav.models.motion import dead_reckon, follow_route


def test_east_at_two_metres_per_second_for_ten_seconds() -> None:
    assert dead_reckon(5.0, -3.0, math.pi / 2, 2.0, 10.0) == pytest.approx((5.0, 17.0), abs=1e-12)


def test_negative_time_goes_back_along_the_heading() -> None:
    assert dead_reckon(0.0, 0.0, 0.0, 1.5, -4.0) == pytest.approx((-6.0, 0.0), abs=1e-12)


# --- follow_route ---------------------------------------------------------------------------------


def test_empty_route_equals_dead_reckon() -> None:
    for stop in (False, True):
        north, east, course, passed = follow_route(1.0, 2.0, 0.3, 1.5, 10.0, [], stop_at_end=stop)
        assert (north, east) == pytest.approx(dead_reckon(1.0, 2.0, 0.3, 1.5, 10.0), abs=1e-12)
        assert (course, passed) == (0.3, 0)


def test_along_the_first_leg_then_round_the_corner() -> None:
    route = [(10.0, 0.0), (10.0, 10.0)]
    assert follow_route(0.0, 0.0, 0.0, 1.0, 4.0, route) == pytest.approx((4.0, 0.0, 0.0, 0), abs=1e-12)
    assert follow_route(0.0, 0.0, 0.0, 1.0, 15.0, route) == pytest.approx((10.0, 5.0, math.pi / 2, 1), abs=1e-12)
    # Exactly at the corner the point counts as passed and the course is the next leg's.
    assert follow_route(0.0, 0.0, 0.0, 1.0, 10.0, route) == pytest.approx((10.0, 0.0, math.pi / 2, 1), abs=1e-12)


def test_past_the_last_point_carries_on_or_stops() -> None:
    route = [(10.0, 0.0), (10.0, 10.0)]
    assert follow_route(0.0, 0.0, 0.0, 1.0, 25.0, route) == pytest.approx((10.0, 15.0, math.pi / 2, 2), abs=1e-12)
    stopped = follow_route(0.0, 0.0, 0.0, 1.0, 25.0, route, stop_at_end=True)
    assert stopped == pytest.approx((10.0, 10.0, math.pi / 2, 2), abs=1e-12)
    short = follow_route(0.0, 0.0, 0.0, 1.0, 15.0, route, stop_at_end=True)  # not there yet: no stop
    assert short == pytest.approx((10.0, 5.0, math.pi / 2, 1), abs=1e-12)


def test_zero_length_legs_keep_the_course_and_count_as_passed() -> None:
    # The first point is where the vehicle is: no direction, course kept, passed at once.
    assert follow_route(0.0, 0.0, 1.0, 1.0, 5.0, [(0.0, 0.0), (10.0, 0.0)]) == pytest.approx(
        (5.0, 0.0, 0.0, 1), abs=1e-12
    )
    assert follow_route(0.0, 0.0, 1.0, 1.0, 0.0, [(0.0, 0.0)], stop_at_end=True) == (0.0, 0.0, 1.0, 1)
    dup = follow_route(0.0, 0.0, 0.0, 2.0, 10.0, [(10.0, 0.0), (10.0, 0.0), (10.0, 10.0)])
    assert dup == pytest.approx((10.0, 10.0, math.pi / 2, 3), abs=1e-12)
    here = follow_route(3.0, 4.0, 1.0, 1.0, 7.0, [(3.0, 4.0)], stop_at_end=True)
    assert here == (3.0, 4.0, 1.0, 1)


def test_standing_still_or_negative_time_does_not_move() -> None:
    route = [(10.0, 0.0)]
    assert follow_route(0.0, 0.0, 1.0, 0.0, 50.0, route) == pytest.approx((0.0, 0.0, 0.0, 0), abs=1e-12)
    assert follow_route(0.0, 0.0, 1.0, 1.0, -5.0, route) == pytest.approx((0.0, 0.0, 0.0, 0), abs=1e-12)

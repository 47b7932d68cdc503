"""LOS guidance: track convergence, the reached rule, cross-track sign, waypoint lists."""

from __future__ import annotations

import math

import pytest

from coopnav.errors import ConfigError
from sim.guidance import GuidanceParams, Waypoint, WaypointFollower, cross_track_error, los_heading, reached
from sim.vehicle import VehicleParams, VehicleState, step

DT = 0.1


def test_converges_onto_the_track_from_20_m_off() -> None:
    # Track due east from (0, 0) to (0, 200); start 20 m north (port) of it, heading east.
    prev: Waypoint = (0.0, 0.0)
    wp: Waypoint = (0.0, 200.0)
    vp = VehicleParams()
    gp = GuidanceParams()
    state = VehicleState.start(vp, 20.0, 0.0, math.pi / 2, speed=1.5)
    assert cross_track_error(state.north, state.east, prev, wp) == pytest.approx(-20.0)
    worst_after_100 = 0.0
    while state.east < 190.0:
        step(state, vp, los_heading(state.north, state.east, prev, wp, gp.lookahead_m), 1.5, DT)
        if state.east > 100.0:
            worst_after_100 = max(worst_after_100, abs(cross_track_error(state.north, state.east, prev, wp)))
        assert state.t < 300.0
    assert worst_after_100 < 0.5
    assert worst_after_100 > 0.0  # it really came from off track


def test_los_heading_geometry() -> None:
    prev: Waypoint = (0.0, 0.0)
    wp: Waypoint = (100.0, 0.0)  # due north
    assert los_heading(50.0, 0.0, prev, wp, 15.0) == pytest.approx(0.0)
    # 15 m to starboard (east) with 15 m lookahead: steer 45 deg to port.
    assert los_heading(50.0, 15.0, prev, wp, 15.0) == pytest.approx(-math.pi / 4)
    assert los_heading(50.0, -15.0, prev, wp, 15.0) == pytest.approx(math.pi / 4)
    # Past the end of the leg LOS keeps steering along the track line.
    assert los_heading(150.0, 0.0, prev, wp, 15.0) == pytest.approx(0.0)
    # A leg heading south-west.
    assert los_heading(0.0, 0.0, (0.0, 0.0), (-10.0, -10.0), 5.0) == pytest.approx(-3 * math.pi / 4)


def test_degenerate_leg_is_pure_pursuit_and_never_nan() -> None:
    same: Waypoint = (10.0, 10.0)
    assert los_heading(0.0, 0.0, same, same, 15.0) == pytest.approx(math.pi / 4)
    assert los_heading(10.0, 10.0, same, same, 15.0) == 0.0
    assert cross_track_error(3.0, 4.0, same, same) == 0.0


def test_cross_track_error_is_positive_to_starboard() -> None:
    north_leg: tuple[Waypoint, Waypoint] = ((0.0, 0.0), (100.0, 0.0))
    assert cross_track_error(20.0, 7.0, *north_leg) == pytest.approx(7.0)  # east of a northbound track
    assert cross_track_error(20.0, -7.0, *north_leg) == pytest.approx(-7.0)
    east_leg: tuple[Waypoint, Waypoint] = ((0.0, 0.0), (0.0, 100.0))
    assert cross_track_error(-3.0, 50.0, *east_leg) == pytest.approx(3.0)  # south of an eastbound track


def test_reached_inside_the_radius_or_past_the_end_only() -> None:
    prev: Waypoint = (0.0, 0.0)
    wp: Waypoint = (100.0, 0.0)
    assert not reached(90.0, 0.0, prev, wp, 5.0)  # 10 m short
    assert not reached(96.0, 4.0, prev, wp, 5.0)  # 5.66 m away, not past
    assert reached(96.0, 0.0, prev, wp, 5.0)  # inside the radius
    assert reached(100.0, 5.0, prev, wp, 5.0)  # on the radius
    assert reached(100.5, 40.0, prev, wp, 5.0)  # far off track but past the end
    assert not reached(99.5, 40.0, prev, wp, 5.0)
    # A leg without length is reached by the radius only.
    assert reached(3.0, 4.0, wp, wp, 5.0) is False
    assert reached(99.0, 1.0, wp, wp, 5.0) is True


def test_a_square_is_completed_in_order() -> None:
    square: list[Waypoint] = [(100.0, 0.0), (100.0, 100.0), (0.0, 100.0), (0.0, 0.0)]
    vp = VehicleParams()
    gp = GuidanceParams()
    state = VehicleState.start(vp, 0.0, 0.0, 0.0, speed=1.5)
    prev: Waypoint = (0.0, 0.0)
    order: list[int] = []
    index = 0
    while index < len(square):
        if reached(state.north, state.east, prev, square[index], gp.arrival_radius_m):
            order.append(index)
            prev = square[index]
            index += 1
            continue
        step(state, vp, los_heading(state.north, state.east, prev, square[index], gp.lookahead_m), 1.5, DT)
        assert state.t < 600.0, "square not completed"
    assert order == [0, 1, 2, 3]
    # Four 100 m legs at 1.5 m/s, less the corners cut by the arrival radius and lookahead.
    assert 200.0 < state.t < 400.0 / 1.5
    assert math.hypot(state.north, state.east) < 10.0


def test_waypoint_follower_completes_the_square() -> None:
    square: list[Waypoint] = [(100.0, 0.0), (100.0, 100.0), (0.0, 100.0), (0.0, 0.0)]
    vp = VehicleParams()
    follower = WaypointFollower(square, GuidanceParams(), start=(0.0, 0.0))
    state = VehicleState.start(vp, 0.0, 0.0, 0.0, speed=1.5)
    seen = [follower.index]
    while (heading := follower.heading(state.north, state.east)) is not None:
        if follower.index != seen[-1]:
            seen.append(follower.index)
        step(state, vp, heading, 1.5, DT)
        assert state.t < 600.0
    assert seen == [0, 1, 2, 3]
    assert follower.done
    assert follower.index == 4
    assert follower.prev_wp == (0.0, 0.0)
    assert follower.heading(0.0, 0.0) is None


def test_follower_skips_every_waypoint_reached_at_once() -> None:
    follower = WaypointFollower([(1.0, 0.0), (2.0, 0.0), (50.0, 0.0)], GuidanceParams(), start=(0.0, 0.0))
    assert follower.heading(0.0, 0.0) == pytest.approx(0.0)
    assert follower.index == 2
    assert follower.prev_wp == (2.0, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"arrival_radius_m": 0.0}, r"arrival_radius_m=0.0 m must be > 0"),
        ({"lookahead_m": -5.0}, r"lookahead_m=-5.0 m must be > 0"),
        ({"lookahead_m": float("inf")}, r"lookahead_m=inf m is not a finite number"),
    ],
)
def test_params_validation_names_the_field(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        GuidanceParams(**kwargs)


def test_follower_validation_names_the_waypoint() -> None:
    with pytest.raises(ConfigError, match=r"waypoints=\[\] is empty"):
        WaypointFollower([], GuidanceParams(), start=(0.0, 0.0))
    with pytest.raises(ConfigError, match=r"waypoints\[1\]\[0\]=nan m is not a finite number"):
        WaypointFollower([(1.0, 1.0), (math.nan, 2.0)], GuidanceParams(), start=(0.0, 0.0))
    with pytest.raises(ConfigError, match=r"start\[1\]=inf m"):
        WaypointFollower([(1.0, 1.0)], GuidanceParams(), start=(0.0, math.inf))

"""Formations: the carrot's offset abeam, the moved track's turns, and keeping clear of neighbours."""

from __future__ import annotations

import dataclasses
import math

import pytest
from tolerances import float_tolerance

from coopnav.errors import ConfigError, MessageError
from coopnav.messages import NavSample, RelativeEstimate, StatusReport
from coopnav.planner import FtlConfig, FtlFollower, FtlFollowerConfig, plan
from coopnav.planner.carrot import carrot_waypoint
from coopnav.planner.formation import formation_waypoint
from coopnav.planner.neighbours import Neighbour, clear_of, neighbours_now

TOL = float_tolerance(600.0, 16)
#: The LV at the origin flying north to (100, 0), then east to (100, 50).
REPORT = StatusReport(0.0, 0.0, "lv", 0.0, 0.0, 5.0, 0.0, 1.5, (100.0, 0.0), (100.0, 50.0))
CFG = FtlConfig(d_min_m=8.0, safety_margin_m=7.2, starboard_m=25.0)


def test_the_carrot_is_abeam_to_starboard_or_port() -> None:
    assert carrot_waypoint((100.0, 0.0), 0.0, 10.0, 25.0) == pytest.approx((90.0, 25.0), abs=TOL)
    assert carrot_waypoint((100.0, 0.0), 0.0, 10.0, -25.0) == pytest.approx((90.0, -25.0), abs=TOL)
    # Heading east, starboard is south.
    assert carrot_waypoint((0.0, 0.0), math.pi / 2.0, 10.0, 25.0) == pytest.approx((-25.0, -10.0), abs=TOL)


def test_the_moved_track_turns_where_the_moved_legs_meet() -> None:
    # A right-angle starboard turn at (100, 0): inside it (starboard) the corner is 25 m before and
    # 25 m inside; outside (port) 25 m beyond and 25 m outside.
    assert formation_waypoint((100.0, 0.0), 0.0, (100.0, 50.0), 25.0) == pytest.approx((75.0, 25.0), abs=TOL)
    assert formation_waypoint((100.0, 0.0), 0.0, (100.0, 50.0), -25.0) == pytest.approx((125.0, -25.0), abs=TOL)
    # Straight on, or with no next leg known: abeam of the waypoint.
    assert formation_waypoint((100.0, 0.0), 0.0, (200.0, 0.0), 25.0) == pytest.approx((100.0, 25.0), abs=TOL)
    assert formation_waypoint((100.0, 0.0), 0.0, None, 25.0) == pytest.approx((100.0, 25.0), abs=TOL)
    # A U-turn (the moved lines never meet): abeam too. No offset: the waypoint itself.
    assert formation_waypoint((100.0, 0.0), 0.0, (0.0, 20.0), 25.0) == pytest.approx((100.0, 25.0), abs=TOL)
    assert formation_waypoint((100.0, 0.0), 0.0, (100.0, 50.0), 0.0) == (100.0, 0.0)


def test_the_planner_puts_the_carrot_astern_of_the_moved_corner() -> None:
    cmd = plan(CFG, REPORT, None, (-10.0, 25.0), 0.0, 0.0, 0.0)
    # d_offset = d_min (no drift since the correction, no covariance): 8 m astern of (75, 25).
    assert cmd.d_offset_m == 8.0
    assert cmd.carrot == pytest.approx((67.0, 25.0), abs=TOL)
    assert not cmd.safety_adjusted
    # The same report with no offset is the thesis's carrot, 8 m astern of the LV's waypoint.
    thesis = plan(dataclasses.replace(CFG, starboard_m=0.0), REPORT, None, (-10.0, 0.0), 0.0, 0.0, 0.0)
    assert thesis.carrot == pytest.approx((92.0, 0.0), abs=TOL)


def test_a_starboard_offset_is_checked() -> None:
    with pytest.raises(ConfigError, match=r"^starboard_m=nan m"):
        FtlConfig(starboard_m=math.nan)


def test_neighbours_are_predicted_along_their_plan_and_corrected() -> None:
    fv2 = StatusReport(10.0, 11.0, "fv2", 0.0, 50.0, 10.0, 0.0, 2.0, (100.0, 50.0), None)
    correction = RelativeEstimate(12.0, 3.0, -2.0, (1.0, 0.0, 0.0, 1.0))
    (n,) = neighbours_now([fv2], 15.0, correction)
    assert (n.vehicle, n.speed) == ("fv2", 2.0)
    assert n.position == pytest.approx((13.0, 48.0), abs=TOL)  # 10 m on at 2 m/s, then corrected


def test_a_command_is_pushed_out_of_a_neighbours_clearance_and_slowed_behind_it() -> None:
    cfg = dataclasses.replace(CFG, starboard_m=0.0)
    ahead = Neighbour("fv2", (17.0, 0.0), 1.0)
    # Steering north at 2 m/s to (12, 0), 17 m behind a neighbour flying 1 m/s: the waypoint goes
    # to its clearance (15.2 m) short of it, the speed to its 1 m/s plus the gain times the gap left.
    point, speed, changed = clear_of(cfg, (12.0, 0.0), 2.0, (0.0, 0.0), [ahead])
    assert changed
    assert point == pytest.approx((17.0 - cfg.clearance_m, 0.0), abs=TOL)
    assert speed == pytest.approx(1.0 + cfg.gap_gain_per_s * (17.0 - cfg.clearance_m), abs=TOL)
    # 10 m behind it, inside its clearance: pushed out radially (a neighbour is not turned away from).
    close = Neighbour("fv2", (10.0, 0.0), 1.0)
    point, speed, changed = clear_of(cfg, (12.0, 0.0), 2.0, (0.0, 0.0), [close])
    assert changed
    assert point == pytest.approx((10.0 + cfg.clearance_m, 0.0), abs=TOL)
    assert speed == cfg.fv_min_speed_mps  # 1 + 0.1 * (10 - 15.2) < 1: as slow as it can fly
    # The same neighbour abeam (90 degrees off the way to the waypoint) is flown past at speed.
    beside = Neighbour("fv2", (0.0, 20.0), 1.0)
    assert clear_of(cfg, (50.0, 0.0), 2.0, (0.0, 0.0), [beside]) == ((50.0, 0.0), 2.0, False)


def test_the_follower_keeps_clear_of_a_neighbour_it_hears_of() -> None:
    fv = FtlFollower("fv1", "lv", FtlFollowerConfig(ftl=dataclasses.replace(CFG, starboard_m=0.0)))
    own = NavSample(1.0, "fv1", -20.0, 0.0, 10.0, 0.0, 1.5)
    # fv2 sits on fv1's carrot (92, 0), holding there.
    fv2 = StatusReport(0.5, 1.0, "fv2", 92.0, 0.0, 10.0, 0.0, 0.0, None, None)
    act = fv.step(1.0, own, REPORT, None, heard=[fv2])
    assert act.state == "follow"
    assert math.dist(act.waypoint, (92.0, 0.0)) == pytest.approx(CFG.clearance_m, abs=TOL)
    assert [n.vehicle for n in fv.neighbours] == ["fv2"]
    with pytest.raises(MessageError, match=r"^heard report of 'lv': pass this FV's leader's reports as report=, not"):
        fv.step(2.0, dataclasses.replace(own, t=2.0), None, None, heard=[REPORT])


def test_a_followers_report_is_in_the_fvs_own_frame_a_neighbours_in_the_leaders() -> None:
    cfg = FtlFollowerConfig(ftl=dataclasses.replace(CFG, starboard_m=0.0))
    fv = FtlFollower("fv1", "lv", cfg, followers=("fv2",))
    correction = RelativeEstimate(1.0, 3.0, -2.0, (1.0, 0.0, 0.0, 1.0))
    own = NavSample(1.0, "fv1", -10.0, 0.0, 10.0, 0.0, 1.5)
    held = [StatusReport(0.5, 1.0, name, -40.0, 30.0, 10.0, 0.0, 0.0, None, None) for name in ("fv2", "fv3")]
    fv.step(1.0, own, REPORT, correction, heard=held)
    positions = {n.vehicle: n.position for n in fv.neighbours}
    assert positions["fv2"] == pytest.approx((-40.0, 30.0), abs=TOL)  # its follower: no correction
    assert positions["fv3"] == pytest.approx((-37.0, 28.0), abs=TOL)  # a neighbour: the LV frame's correction

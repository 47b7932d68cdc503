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
from coopnav.planner.neighbours import Neighbour, clear_of, neighbour_allowance, neighbours_now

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


# --- the relative estimate's uncertainty: who gives way -----------------------------------------
#: The "along" rule (as formation-4's followers), a neighbour 20 m off, 0.25 of it ahead of the FV's beam.
ALONG = dataclasses.replace(CFG, starboard_m=0.0, offset_rule="along")
BESIDE_AHEAD = (5.0, math.sqrt(20.0**2 - 5.0**2))
#: A correction good to 1.5 m along every direction (2.25 m^2).
SURE = RelativeEstimate(0.0, 0.0, 0.0, (2.25, 0.0, 0.0, 2.25))


def test_a_neighbour_is_as_uncertain_as_the_two_corrections_together() -> None:
    fv2 = StatusReport(0.0, 0.0, "fv2", 10.0, 20.0, 10.0, 0.0, 1.5, None, None)
    tilted = RelativeEstimate(0.0, 1.0, 2.0, (4.0, 1.0, 1.0, 9.0))
    (n,) = neighbours_now([fv2], 0.0, tilted)
    # Its own correction's error is not reported: taken as the FV's, independent of it.
    assert n.covariance == (8.0, 2.0, 2.0, 18.0)
    # With no correction (a follower's own followers, in its frame): known as reported.
    (own,) = neighbours_now([fv2], 0.0, None)
    assert own.covariance == (0.0, 0.0, 0.0, 0.0)
    # The allowance is the carrot's: the quantile of the sigma along the line from it to the FV,
    # here north-south (the FV 30 m south of it, corrected to (11, 22)): z * sqrt(8).
    south = neighbour_allowance(ALONG, (-19.0, 22.0), n)
    assert south == pytest.approx(ALONG.separation_z * math.sqrt(8.0), abs=TOL)
    assert neighbour_allowance(ALONG, (-19.0, 22.0), own) == 0.0
    assert neighbour_allowance(ALONG, n.position, n) == 0.0  # on it: no line, nothing to add along it


def test_of_two_followers_too_near_for_what_they_know_the_one_astern_gives_way() -> None:
    own, waypoint, speed = (0.0, 0.0), (600.0, 0.0), 2.0
    exact = Neighbour("fv2", BESIDE_AHEAD, 1.5)
    # Known exactly, 20 m off and 76 degrees off the way north: beyond the clearance, flown past.
    assert clear_of(ALONG, waypoint, speed, own, [exact]) == (waypoint, speed, False)
    # As uncertain as two 1.5 m corrections, its clearance grows by z * 1.5 * sqrt(2) (7.9 m) to
    # 23.1 m: the FV, which has it forward of its beam, slows to its speed plus the gain times the
    # gap left (20 m less the widened clearance, < 0: it drops back).
    (unsure,) = neighbours_now([StatusReport(0.0, 0.0, "fv2", *BESIDE_AHEAD, 10.0, 0.0, 1.5)], 0.0, SURE)
    allowance = ALONG.separation_z * 1.5 * math.sqrt(2.0)
    assert neighbour_allowance(ALONG, own, unsure) == pytest.approx(allowance, abs=TOL)
    point, slower, changed = clear_of(ALONG, waypoint, speed, own, [unsure])
    assert (point, changed) == (waypoint, True)
    assert slower == pytest.approx(1.5 + ALONG.gap_gain_per_s * (20.0 - ALONG.clearance_m - allowance), abs=TOL)
    assert slower < 1.5
    # The neighbour sees the FV as the same difference of corrections the other way round: astern
    # of its beam, so it runs on (exactly one of the two gives way).
    mirrored = dataclasses.replace(unsure, position=(-BESIDE_AHEAD[0], -BESIDE_AHEAD[1]))
    assert clear_of(ALONG, waypoint, speed, own, [mirrored]) == (waypoint, speed, False)


def test_the_widened_clearance_only_slows_it_never_pushes_its_waypoint_across() -> None:
    # The waypoint 10 m from the believed neighbour, 20 m from it widened: pushed out to the
    # plain clearance only (pushed further from where the neighbour is only believed to be,
    # it would go across the formation toward the others).
    own = (0.0, 0.0)
    fv2 = Neighbour("fv2", (30.0, 0.0), 1.5, (50.0, 0.0, 0.0, 50.0))
    point, _, changed = clear_of(ALONG, (20.0, 0.0), 2.0, own, [fv2])
    assert changed
    assert point == pytest.approx((30.0 - ALONG.clearance_m, 0.0), abs=TOL)

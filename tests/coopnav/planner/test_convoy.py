"""coopnav.planner.convoy: slots and the slotted plan a follower reports."""

from __future__ import annotations

import math

import pytest
from tolerances import float_tolerance

from coopnav.errors import ConfigError
from coopnav.messages import RelativeEstimate, StatusReport
from coopnav.planner.convoy import Slot, slotted_plan

#: The LV at the origin flying north to (100, 0), then east to (100, 50).
REPORT = StatusReport(10.0, 11.0, "lv", 0.0, 0.0, 5.0, 0.0, 1.5, (100.0, 0.0), (100.0, 50.0))
TOL = float_tolerance(100.0, 8)


def test_a_slot_is_astern_and_to_starboard_of_the_leg() -> None:
    slot = Slot(astern_m=10.0, starboard_m=4.0)
    # Heading north: astern is south, starboard east.
    assert slot.place((100.0, 0.0), 0.0) == pytest.approx((90.0, 4.0), abs=TOL)
    # Heading east: astern is west, starboard south.
    assert slot.place((100.0, 50.0), math.pi / 2.0) == pytest.approx((96.0, 40.0), abs=TOL)
    assert Slot().place((3.0, -2.0), 1.234) == pytest.approx((3.0, -2.0), abs=TOL)


def test_the_slotted_plan_moves_each_waypoint_in_its_own_legs_frame() -> None:
    plan = slotted_plan(REPORT, None, Slot(astern_m=10.0))
    assert plan.previous_wp == pytest.approx((-10.0, 0.0), abs=TOL)
    assert plan.current_wp == pytest.approx((90.0, 0.0), abs=TOL)
    assert plan.next_wp == pytest.approx((100.0, 40.0), abs=TOL)  # 10 m back along the eastward leg
    assert plan.speed == 1.5
    assert plan.course(-1.0) == pytest.approx(0.0, abs=TOL)  # the slotted leg runs north too


def test_the_correction_moves_the_plan_into_the_followers_frame() -> None:
    correction = RelativeEstimate(9.0, 3.0, -2.0, (1.0, 0.0, 0.0, 1.0))
    plain, moved = slotted_plan(REPORT, None, Slot(10.0, 2.0)), slotted_plan(REPORT, correction, Slot(10.0, 2.0))
    for a, b in ((plain.previous_wp, moved.previous_wp), (plain.current_wp, moved.current_wp),
                 (plain.next_wp, moved.next_wp)):  # fmt: skip
        assert a is not None
        assert b is not None
        assert (b[0] - a[0], b[1] - a[1]) == pytest.approx((3.0, -2.0), abs=TOL)


def test_a_leader_with_no_waypoint_gives_a_plan_without_one() -> None:
    done = StatusReport(10.0, 11.0, "lv", 5.0, 5.0, 5.0, 0.0, 0.0)
    plan = slotted_plan(done, None, Slot(astern_m=8.0))
    assert (plan.current_wp, plan.next_wp) == (None, None)
    assert plan.previous_wp == pytest.approx((-3.0, 5.0), abs=TOL)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"astern_m": -1.0}, r"^astern_m=-1\.0 m must be >= 0"), ({"starboard_m": math.nan}, r"^starboard_m=nan m")],
)
def test_a_bad_slot_is_one_line(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        Slot(**kwargs)

"""Dead reckoning forward."""

from __future__ import annotations

import math

import pytest

from coopnav.models.motion import dead_reckon


def test_east_at_two_metres_per_second_for_ten_seconds() -> None:
    assert dead_reckon(5.0, -3.0, math.pi / 2, 2.0, 10.0) == pytest.approx((5.0, 17.0), abs=1e-12)


def test_negative_time_goes_back_along_the_heading() -> None:
    assert dead_reckon(0.0, 0.0, 0.0, 1.5, -4.0) == pytest.approx((-6.0, 0.0), abs=1e-12)

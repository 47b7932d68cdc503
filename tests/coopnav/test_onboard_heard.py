"""coopnav.onboard: other vehicles' status reports reach the follower's clearance, never the LV's track."""

from __future__ import annotations

from coopnav.messages import NavSample, StatusReport
from coopnav.onboard import OnboardConfig, OnboardController

LV = StatusReport(0.0, 0.5, "lv", 0.0, 0.0, 5.0, 0.0, 1.5, (100.0, 0.0), None)


def report(t: float, vehicle: str, north: float) -> StatusReport:
    return StatusReport(t, t + 0.5, vehicle, north, 30.0, 10.0, 0.0, 0.0, None, None)


def test_a_neighbours_reports_are_heard_but_are_not_the_lvs_track() -> None:
    ctl = OnboardController(OnboardConfig(vehicle="fv1", leader="lv", estimator=None))
    nav = NavSample(1.0, "fv1", -20.0, 0.0, 10.0, 0.0, 1.5)
    ctl.step(1.0, nav, [LV, report(0.0, "fv2", -40.0)])
    ctl.step(2.0, NavSample(2.0, "fv1", -20.0, 0.0, 10.0, 0.0, 1.5), [report(1.5, "fv2", 60.0)])
    # The newest of fv2's reports, 100 m on from the first: the LV's odometer (Eq. 27) has not moved.
    assert [(n.vehicle, n.position) for n in ctl.follower.neighbours] == [("fv2", (60.0, 30.0))]
    assert ctl.distances_m == (0.0, 0.0)

"""The thesis's closed-form relative-navigation correction procedure."""

from coopnav.correction.multi_point import multi_point_correction, solve_multi_point
from coopnav.correction.result import Correction
from coopnav.correction.testpoints import (
    THESIS_LAYOUTS,
    ObservabilityReport,
    TestPointLayout,
    auto_transit_time,
    check_observability,
    place_test_points,
    relative_test_point,
)
from coopnav.correction.thesis import thesis_two_point_correction
from coopnav.correction.two_point import solve_two_point, two_point_correction

__all__ = [
    "THESIS_LAYOUTS",
    "Correction",
    "ObservabilityReport",
    "TestPointLayout",
    "auto_transit_time",
    "check_observability",
    "multi_point_correction",
    "place_test_points",
    "relative_test_point",
    "solve_multi_point",
    "solve_two_point",
    "thesis_two_point_correction",
    "two_point_correction",
]

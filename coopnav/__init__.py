"""coopnav: cooperative navigation of AUVs from odometry and inter-vehicle ranges."""

import logging

from coopnav.correction import (
    THESIS_LAYOUTS,
    Correction,
    TestPointLayout,
    multi_point_correction,
    two_point_correction,
)
from coopnav.errors import ConfigError, CoopnavError, GeometryError, LogFormatError, MessageError
from coopnav.messages import (
    GroundTruth,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
)

__version__ = "0.1.0"

# A library logs; the application decides where the records go.
logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "THESIS_LAYOUTS",
    "ConfigError",
    "CoopnavError",
    "Correction",
    "GeometryError",
    "GroundTruth",
    "LogFormatError",
    "MessageError",
    "NavSample",
    "RangeMeasurement",
    "RelativeEstimate",
    "StatusReport",
    "TestPointLayout",
    "multi_point_correction",
    "two_point_correction",
]

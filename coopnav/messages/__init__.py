"""Typed, immutable message records: coopnav's vocabulary.

Every record is a frozen, slotted dataclass validated on construction, so an
estimator never sees a NaN position or a negative range. Times are float
seconds on the log's own time base (nanoseconds appear only at the bag
boundary). Positions are NED metres, angles radians from north toward east
(see :mod:`coopnav.frames`).

The records are grouped by who makes them: :mod:`~coopnav.messages.sensing` (DR, ranges,
truth), :mod:`~coopnav.messages.comms` (what the vehicles send each other) and
:mod:`~coopnav.messages.estimate` (an estimator's output); every name is re-exported here.
"""

from coopnav.messages.comms import CommsEvent, Point2, StatusReport, StatusRequest, WaypointCommand
from coopnav.messages.estimate import ESTIMATE_STATUSES, EstimateStatus, RelativeEstimate
from coopnav.messages.sensing import GroundTruth, NavSample, RangeMeasurement

__all__ = [
    "ESTIMATE_STATUSES",
    "CommsEvent",
    "EstimateStatus",
    "GroundTruth",
    "Message",
    "NavSample",
    "Point2",
    "RangeMeasurement",
    "RelativeEstimate",
    "StatusReport",
    "StatusRequest",
    "WaypointCommand",
]

Message = (
    NavSample
    | RangeMeasurement
    | StatusReport
    | StatusRequest
    | GroundTruth
    | WaypointCommand
    | CommsEvent
    | RelativeEstimate
)

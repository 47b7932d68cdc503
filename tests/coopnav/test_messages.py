"""Tests for coopnav.messages: validation and immutability of the message records."""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import numpy as np
import pytest

from coopnav.errors import CoopnavError, MessageError
from coopnav.messages import (
    GroundTruth,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
)

NAV = NavSample(t=1.0, vehicle="fv", north=10.0, east=-5.0, depth=3.0, heading=0.5, speed=1.5)
RNG = RangeMeasurement(t=2.0, src="fv", dst="lv", range_m=123.4, sigma_m=0.5)
STATUS = StatusReport(
    t_sent=3.0,
    t_received=3.5,
    vehicle="lv",
    north=100.0,
    east=200.0,
    depth=5.0,
    course=1.0,
    speed=1.2,
    current_wp=(1.0, 2.0),
    next_wp=(3.0, 4.0),
)
TRUTH = GroundTruth(t=4.0, vehicle="lv", north=1.0, east=2.0, depth=3.0, heading=-0.5)
EST = RelativeEstimate(t=5.0, offset_north=1.5, offset_east=-2.5, covariance=(4.0, 1.0, 1.0, 9.0))

RECORDS: list[Any] = [NAV, RNG, STATUS, TRUTH, EST]


def rebuild(record: Any, **changes: Any) -> Any:
    """Construct a copy of ``record`` with ``changes``, running its validation."""
    return dataclasses.replace(record, **changes)


def test_valid_records_keep_their_values() -> None:
    assert (NAV.t, NAV.vehicle, NAV.north, NAV.east, NAV.depth) == (1.0, "fv", 10.0, -5.0, 3.0)
    assert (NAV.heading, NAV.speed) == (0.5, 1.5)
    assert (RNG.src, RNG.dst, RNG.range_m, RNG.sigma_m) == ("fv", "lv", 123.4, 0.5)
    assert STATUS.current_wp == (1.0, 2.0)
    assert STATUS.next_wp == (3.0, 4.0)
    assert TRUTH.heading == -0.5
    np.testing.assert_array_equal(EST.offset, [1.5, -2.5])
    np.testing.assert_array_equal(EST.cov, [[4.0, 1.0], [1.0, 9.0]])
    assert EST.cov.shape == (2, 2)
    assert EST.cov.dtype == np.float64


def test_zero_range_and_zero_speed_are_valid() -> None:
    assert rebuild(RNG, range_m=0.0).range_m == 0.0
    assert rebuild(NAV, speed=0.0).speed == 0.0
    assert rebuild(STATUS, speed=0.0, t_received=STATUS.t_sent).speed == 0.0
    assert rebuild(STATUS, current_wp=None, next_wp=None).current_wp is None


# --- NaN and infinite fields ------------------------------------------------------

NON_FINITE_CASES = [
    (NAV, "t", "NavSample"),
    (NAV, "north", "NavSample"),
    (NAV, "east", "NavSample"),
    (NAV, "depth", "NavSample"),
    (NAV, "heading", "NavSample"),
    (NAV, "speed", "NavSample"),
    (RNG, "t", "RangeMeasurement"),
    (RNG, "range_m", "RangeMeasurement"),
    (RNG, "sigma_m", "RangeMeasurement"),
    (STATUS, "t_sent", "StatusReport"),
    (STATUS, "t_received", "StatusReport"),
    (STATUS, "north", "StatusReport"),
    (STATUS, "east", "StatusReport"),
    (STATUS, "depth", "StatusReport"),
    (STATUS, "course", "StatusReport"),
    (STATUS, "speed", "StatusReport"),
    (TRUTH, "t", "GroundTruth"),
    (TRUTH, "north", "GroundTruth"),
    (TRUTH, "east", "GroundTruth"),
    (TRUTH, "depth", "GroundTruth"),
    (TRUTH, "heading", "GroundTruth"),
    (EST, "t", "RelativeEstimate"),
    (EST, "offset_north", "RelativeEstimate"),
    (EST, "offset_east", "RelativeEstimate"),
]


@pytest.mark.parametrize(("record", "field", "cls"), NON_FINITE_CASES)
def test_nan_field_rejected(record: Any, field: str, cls: str) -> None:
    with pytest.raises(MessageError, match=rf"^{cls}\.{field}=nan is not finite"):
        rebuild(record, **{field: math.nan})


@pytest.mark.parametrize(("record", "field", "cls"), NON_FINITE_CASES)
def test_infinite_field_rejected(record: Any, field: str, cls: str) -> None:
    # t_received=+inf is after t_sent, so every field reaches the finiteness check.
    with pytest.raises(MessageError, match=rf"^{cls}\.{field}=inf is not finite"):
        rebuild(record, **{field: math.inf})


@pytest.mark.parametrize("field", ["current_wp", "next_wp"])
@pytest.mark.parametrize(("index", "axis"), [(0, "north"), (1, "east")])
def test_status_waypoint_nan_rejected(field: str, index: int, axis: str) -> None:
    wp = [7.0, 8.0]
    wp[index] = math.nan
    with pytest.raises(MessageError, match=rf"StatusReport\.{field}\.{axis}=nan is not finite"):
        rebuild(STATUS, **{field: (wp[0], wp[1])})


# --- negative ranges and speeds ---------------------------------------------------


def test_negative_range_rejected() -> None:
    with pytest.raises(MessageError, match=r"RangeMeasurement\.range_m=-0\.5 is negative"):
        rebuild(RNG, range_m=-0.5)


@pytest.mark.parametrize(("record", "cls"), [(NAV, "NavSample"), (STATUS, "StatusReport")])
def test_negative_speed_rejected(record: Any, cls: str) -> None:
    with pytest.raises(MessageError, match=rf"{cls}\.speed=-1\.0 is negative; it must be >= 0"):
        rebuild(record, speed=-1.0)


@pytest.mark.parametrize("sigma", [0.0, -0.1])
def test_non_positive_range_sigma_rejected(sigma: float) -> None:
    with pytest.raises(MessageError, match=rf"RangeMeasurement\.sigma_m={sigma!r} must be > 0"):
        rebuild(RNG, sigma_m=sigma)


# --- vehicle names ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("record", "field", "cls"),
    [
        (NAV, "vehicle", "NavSample"),
        (RNG, "src", "RangeMeasurement"),
        (RNG, "dst", "RangeMeasurement"),
        (STATUS, "vehicle", "StatusReport"),
        (TRUTH, "vehicle", "GroundTruth"),
    ],
)
def test_empty_vehicle_name_rejected(record: Any, field: str, cls: str) -> None:
    with pytest.raises(MessageError, match=rf"{cls}\.{field} is empty; name the vehicle"):
        rebuild(record, **{field: ""})


def test_range_to_itself_rejected() -> None:
    with pytest.raises(MessageError, match=r"from 'lv' to itself; src and dst must differ"):
        RangeMeasurement(t=0.0, src="lv", dst="lv", range_m=10.0, sigma_m=1.0)


# --- clocks -----------------------------------------------------------------------


def test_status_received_before_sent_rejected() -> None:
    with pytest.raises(MessageError, match=r"received at t=2\.5 before it was sent at t=3\.0; check the two clocks"):
        rebuild(STATUS, t_received=2.5)


def test_status_received_when_sent_is_valid() -> None:
    assert rebuild(STATUS, t_received=3.0).t_received == 3.0


# --- covariance -------------------------------------------------------------------


@pytest.mark.parametrize(
    "cov",
    [
        (1.0, 2.0, 2.0, 1.0),  # symmetric, eigenvalues 3 and -1
        (-1.0, 0.0, 0.0, 1.0),  # negative variance
        (1.0, 0.5, 0.0, 1.0),  # not symmetric
    ],
)
def test_non_psd_covariance_rejected(cov: tuple[float, float, float, float]) -> None:
    with pytest.raises(
        MessageError,
        match=re.escape(f"RelativeEstimate.covariance={cov!r} is not symmetric positive"),
    ):
        rebuild(EST, covariance=cov)


@pytest.mark.parametrize(
    "cov",
    [(math.nan, 0.0, 0.0, 1.0), (1.0, math.inf, math.inf, 1.0), (1.0, 0.0, 0.0, -math.inf)],
)
def test_non_finite_covariance_rejected(cov: tuple[float, float, float, float]) -> None:
    with pytest.raises(MessageError, match=re.escape(f"RelativeEstimate.covariance={cov!r} is not finite")):
        rebuild(EST, covariance=cov)


def test_psd_edge_covariances_accepted() -> None:
    # Singular (rank 1) and zero covariances are positive semi-definite.
    singular = rebuild(EST, covariance=(1.0, 1.0, 1.0, 1.0))
    assert float(np.min(np.linalg.eigvalsh(singular.cov))) == pytest.approx(0.0, abs=1e-12)
    assert rebuild(EST, covariance=(0.0, 0.0, 0.0, 0.0)).covariance == (0.0, 0.0, 0.0, 0.0)
    # Float64 round-off in a product of large numbers is tolerated, relative to the scale.
    big = 1e6
    assert rebuild(EST, covariance=(big, big, big + 1e-4, big)).cov[1, 0] == big + 1e-4


# --- immutability -----------------------------------------------------------------


@pytest.mark.parametrize("record", RECORDS, ids=lambda r: type(r).__name__)
def test_records_are_frozen(record: Any) -> None:
    field = dataclasses.fields(record)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(record, field, 0.0)


@pytest.mark.parametrize("record", RECORDS, ids=lambda r: type(r).__name__)
def test_records_are_slotted(record: Any) -> None:
    assert not hasattr(record, "__dict__")


def test_message_error_is_a_value_error_and_coopnav_error() -> None:
    with pytest.raises(ValueError, match="negative"):
        rebuild(RNG, range_m=-1.0)
    with pytest.raises(CoopnavError):
        rebuild(NAV, vehicle="")

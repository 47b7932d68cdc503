"""What the vehicles sense and record: their DR solutions, the ranges between them, and ground truth."""

from __future__ import annotations

from dataclasses import dataclass

from coopnav import fieldchecks as check
from coopnav.errors import MessageError


@dataclass(frozen=True, slots=True)
class NavSample:
    """A vehicle's own dead-reckoned navigation solution.

    Attributes:
        t: Time (s).
        vehicle: Vehicle name.
        north: DR north position (m).
        east: DR east position (m).
        depth: Depth (m, positive down).
        heading: Heading (rad from north toward east).
        speed: Speed through the water (m/s, >= 0).
    """

    t: float
    vehicle: str
    north: float
    east: float
    depth: float
    heading: float
    speed: float

    def __post_init__(self) -> None:
        check.vehicle("NavSample", "vehicle", self.vehicle)
        check.finite(
            "NavSample", t=self.t, north=self.north, east=self.east, depth=self.depth,
            heading=self.heading, speed=self.speed,
        )  # fmt: skip
        check.non_negative("NavSample", speed=self.speed)


@dataclass(frozen=True, slots=True)
class RangeMeasurement:
    """An acoustic range between two vehicles, or a vehicle and a fixed beacon.

    Attributes:
        t: Time the range applies to (s).
        src: Name of the vehicle that initiated the ranging.
        dst: Name of the vehicle or beacon ranged to.
        range_m: Measured slant range (m, >= 0).
        sigma_m: One-sigma range noise (m, > 0).
    """

    t: float
    src: str
    dst: str
    range_m: float
    sigma_m: float

    def __post_init__(self) -> None:
        check.vehicle("RangeMeasurement", "src", self.src)
        check.vehicle("RangeMeasurement", "dst", self.dst)
        if self.src == self.dst:
            raise MessageError(f"RangeMeasurement from {self.src!r} to itself; src and dst must differ")
        check.finite("RangeMeasurement", t=self.t, range_m=self.range_m, sigma_m=self.sigma_m)
        check.non_negative("RangeMeasurement", range_m=self.range_m)
        if self.sigma_m <= 0.0:
            raise MessageError(f"RangeMeasurement.sigma_m={self.sigma_m!r} must be > 0")


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """A vehicle's true pose, present only in simulated or surveyed logs.

    Attributes:
        t: Time (s).
        vehicle: Vehicle name.
        north: True north position (m).
        east: True east position (m).
        depth: True depth (m).
        heading: True heading (rad).
    """

    t: float
    vehicle: str
    north: float
    east: float
    depth: float
    heading: float

    def __post_init__(self) -> None:
        check.vehicle("GroundTruth", "vehicle", self.vehicle)
        check.finite(
            "GroundTruth", t=self.t, north=self.north, east=self.east, depth=self.depth,
            heading=self.heading,
        )  # fmt: skip

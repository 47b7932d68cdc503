"""A mission's records: :class:`Waypoint` and :class:`Mission`, checked where they are made."""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import FloatArray


def number(name: str, value: object, unit: str) -> float:
    """A real number from a file or a caller, as a float.

    Args:
        name: What it is, for the error.
        value: The value given.
        unit: Its unit, for the error.

    Returns:
        The value as a float.

    Raises:
        ConfigError: If it is not a real number (a string or a bool included).
    """
    # float() would quietly accept "5" and True, so a string or a bool in a TOML
    # file would load as a number; refuse anything that is not a real number.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name}={value!r} is a {type(value).__name__}; give a number in {unit}, e.g. {name} = 1.0")
    try:
        return validate.finite(name, float(value), unit)
    except ConfigError as exc:
        # TOML has nan and inf literals, so say what to write instead.
        raise ConfigError(f"{exc}; give a finite number in {unit}") from None


@dataclass(frozen=True, slots=True)
class Waypoint:
    """One point of a mission.

    Attributes:
        north: North coordinate in the local frame, metres.
        east: East coordinate in the local frame, metres.
        depth: Depth below the surface, metres (>= 0).
        speed: Speed to hold on the leg that ends here, m/s (> 0).
    """

    north: float
    east: float
    depth: float
    speed: float

    def __post_init__(self) -> None:
        validate.magnitude_at_most("north", number("north", self.north, "m"), limits.DISTANCE_M, "m")
        validate.magnitude_at_most("east", number("east", self.east, "m"), limits.DISTANCE_M, "m")
        if number("depth", self.depth, "m") < 0.0:
            raise ConfigError(f"depth={self.depth!r} m must be >= 0; depth is positive down from the surface")
        validate.at_most("depth", self.depth, limits.DEPTH_M, "m")
        if number("speed", self.speed, "m/s") <= 0.0:
            raise ConfigError(f"speed={self.speed!r} m/s must be > 0; give the speed to hold on the leg")
        validate.at_most("speed", self.speed, limits.SPEED_MPS, "m/s")


@dataclass(frozen=True, slots=True)
class Mission:
    """A named sequence of waypoints, flown in order from the first.

    Attributes:
        name: The mission's name (non-empty).
        waypoints: The waypoints, at least one.
    """

    name: str
    waypoints: tuple[Waypoint, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f'name={self.name!r} must be a non-empty string, e.g. name = "survey"')
        # A list would make the frozen Mission unhashable and compare unequal to
        # the same waypoints in a tuple, so store a tuple whatever was given.
        if not isinstance(self.waypoints, tuple | list):
            raise ConfigError(f"waypoints={self.waypoints!r} must be a tuple of Waypoint")
        object.__setattr__(self, "waypoints", tuple(self.waypoints))
        if not self.waypoints:
            raise ConfigError("waypoints=() must hold at least one waypoint; add a [[waypoint]] table")
        if len(self.waypoints) > limits.MISSION_WAYPOINTS.value:
            cap = limits.MISSION_WAYPOINTS
            raise ConfigError(
                f"the mission has {len(self.waypoints)} waypoints, above the limit of {cap.value:g} ({cap.why}); "
                "split it into shorter missions"
            )
        for i, wp in enumerate(self.waypoints):
            if not isinstance(wp, Waypoint):
                raise ConfigError(f"waypoints[{i}]={wp!r} is a {type(wp).__name__}; give a Waypoint")

    def legs(self) -> int:
        """Number of legs: one fewer than the waypoints."""
        return len(self.waypoints) - 1

    def as_array(self) -> FloatArray:
        """The waypoints' horizontal positions.

        Returns:
            ``(north, east)`` in metres, shape ``(K, 2)``.
        """
        return np.array([(wp.north, wp.east) for wp in self.waypoints], dtype=np.float64).reshape(-1, 2)

    def length_m(self) -> float:
        """Horizontal path length from the first waypoint to the last, metres.

        Depth changes are left out: speeds and DR error act on the horizontal track.
        """
        return float(np.linalg.norm(np.diff(self.as_array(), axis=0), axis=1).sum())

"""Missions: the track a vehicle is told to follow, as waypoints in the local NED frame.

A mission is a name and one or more waypoints ``(north, east)`` in metres with a
depth and the speed to hold on the way there. Missions come from TOML files
(:func:`load_mission`), from already-parsed mappings (:func:`mission_from_mapping`)
or from the lawnmower generator (:func:`raster`). Every value is checked where it
enters, so a bad file fails with a message naming the key and where it is.
"""

from __future__ import annotations

import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import FloatArray, deg_to_rad, left_normal, unit_vector
from coopnav.io.configfile import load_toml

#: The sample missions shipped with sim (``box.toml``).
MISSIONS_DIR = Path(__file__).parent / "scenarios" / "missions"

#: Keys of a mission file's top level and of each ``[[waypoint]]`` table, in file order.
MISSION_KEYS: tuple[str, ...] = ("name", "waypoint")
WAYPOINT_KEYS: tuple[str, ...] = ("north", "east", "depth", "speed")
_WAYPOINT_UNITS: Mapping[str, str] = {"north": "m", "east": "m", "depth": "m", "speed": "m/s"}
#: TOML forbids DEL, like the C0 controls, unescaped in a basic string.
_DEL = 0x7F

#: Side of the first cross leg of a raster, looking along the heading.
Turn = Literal["starboard", "port"]

#: The thesis's raster (Fig. 64). Only the count of legs and the LV speed are in
#: the thesis; the line length and spacing are our assumption (see thesis_raster).
THESIS_RASTER_LINES = 11
THESIS_RASTER_LINE_LENGTH_M = 200.0
THESIS_RASTER_LINE_SPACING_M = 20.0
THESIS_RASTER_DEPTH_M = 5.0
THESIS_RASTER_SPEED_MPS = 1.5


def _number(name: str, value: object, unit: str) -> float:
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
        validate.magnitude_at_most("north", _number("north", self.north, "m"), limits.DISTANCE_M, "m")
        validate.magnitude_at_most("east", _number("east", self.east, "m"), limits.DISTANCE_M, "m")
        if _number("depth", self.depth, "m") < 0.0:
            raise ConfigError(f"depth={self.depth!r} m must be >= 0; depth is positive down from the surface")
        validate.at_most("depth", self.depth, limits.DEPTH_M, "m")
        if _number("speed", self.speed, "m/s") <= 0.0:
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


def _check_keys(table: Mapping[str, object], allowed: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(f"{where}: unknown key {key!r}; allowed keys: {', '.join(allowed)}")


def _waypoint_from_mapping(table: object, where: str) -> Waypoint:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} is a {type(table).__name__}; write it as a [[waypoint]] table")
    _check_keys(table, WAYPOINT_KEYS, where)
    for key in WAYPOINT_KEYS:
        if key not in table:
            raise ConfigError(f"{where}: missing key {key!r}; add {key} = <{_WAYPOINT_UNITS[key]}>")
    try:
        return Waypoint(**{key: table[key] for key in WAYPOINT_KEYS})
    except ConfigError as exc:
        # Waypoint checks types and ranges by field name but does not know which table it came from.
        raise ConfigError(f"{where}.{exc}") from None


def mission_from_mapping(data: Mapping[str, object], where: str) -> Mission:
    """Build a mission from parsed TOML (or any mapping of the same shape).

    Args:
        data: The top-level table: ``name`` and a ``waypoint`` array of tables.
        where: Where the data came from (a file name), the start of every message.

    Returns:
        The mission.

    Raises:
        ConfigError: If a key is unknown or missing or a value has the wrong type
            or range; waypoints are named ``waypoint[i]``, counting from 0.
    """
    _check_keys(data, MISSION_KEYS, f"{where}: top level")
    if "name" not in data:
        raise ConfigError(f"{where}: missing key 'name'; add name = \"<mission name>\"")
    if "waypoint" not in data:
        raise ConfigError(f"{where}: missing key 'waypoint'; add at least one [[waypoint]] table")
    tables = data["waypoint"]
    if not isinstance(tables, list) or not tables:
        raise ConfigError(f"{where}: waypoint={tables!r} must be one or more [[waypoint]] tables")
    waypoints = tuple(_waypoint_from_mapping(t, f"{where}: waypoint[{i}]") for i, t in enumerate(tables))
    try:
        return Mission(name=data["name"], waypoints=waypoints)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def load_mission(path: str | os.PathLike[str]) -> Mission:
    """Read a mission TOML file.

    Args:
        path: The file.

    Returns:
        The mission.

    Raises:
        ConfigError: If the file cannot be read, is not TOML, or holds a bad value.
    """
    return mission_from_mapping(load_toml(Path(path), what="mission file"), os.fspath(path))


def _toml_string(text: str) -> str:
    # TOML basic strings need quotes, backslashes and control characters escaped.
    out = []
    for c in text:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == _DEL:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def mission_to_toml(mission: Mission) -> str:
    """Write a mission as TOML text that :func:`load_mission` reads back unchanged.

    Args:
        mission: The mission.

    Returns:
        The TOML text.
    """
    lines = [f"name = {_toml_string(mission.name)}"]
    for wp in mission.waypoints:
        lines.append("")
        lines.append("[[waypoint]]")
        # repr() of a finite float is valid TOML and parses back to the same float.
        lines.extend(f"{key} = {float(getattr(wp, key))!r}" for key in WAYPOINT_KEYS)
    return "\n".join(lines) + "\n"


def check_raster_size(line_length_m: float, line_spacing_m: float, n_lines: int) -> tuple[float, float]:
    """Check a raster's size: every raster (a scenario's or an API call's) is checked here.

    Args:
        line_length_m: Length of each survey line.
        line_spacing_m: Distance between neighbouring lines.
        n_lines: Number of survey lines.

    Returns:
        The line length and spacing as floats.

    Raises:
        ConfigError: If a value is of the wrong type, not positive or above its limit.
    """
    length = validate.positive("line_length_m", _number("line_length_m", line_length_m, "m"), "m", limits.DISTANCE_M)
    spacing = validate.positive(
        "line_spacing_m", _number("line_spacing_m", line_spacing_m, "m"), "m", limits.DISTANCE_M
    )
    validate.int_at_least("n_lines", n_lines, 1, limits.RASTER_LINES)
    return length, spacing


def raster(
    *,
    origin: tuple[float, float] = (0.0, 0.0),
    heading_deg: float = 0.0,
    line_length_m: float,
    line_spacing_m: float,
    n_lines: int,
    depth_m: float,
    speed_mps: float,
    first_turn: Turn = "starboard",
    name: str = "raster",
) -> Mission:
    """A lawnmower search: parallel survey lines joined by short cross legs.

    The first line starts at ``origin`` and runs ``line_length_m`` along the
    heading; each next line is ``line_spacing_m`` to the side of ``first_turn``
    and runs the other way. ``n_lines`` lines give ``2 * n_lines`` waypoints,
    ``2 * n_lines - 1`` legs and a length of
    ``n_lines * line_length_m + (n_lines - 1) * line_spacing_m``.

    Args:
        origin: Start of the first line, ``(north, east)`` metres.
        heading_deg: Direction of the first line, degrees from north toward east.
        line_length_m: Length of each survey line.
        line_spacing_m: Distance between neighbouring lines (the cross legs).
        n_lines: Number of survey lines, >= 1.
        depth_m: Depth of every waypoint.
        speed_mps: Speed on every leg.
        first_turn: Side of the first cross leg, looking along the heading.
        name: The mission's name.

    Returns:
        The mission.

    Raises:
        ConfigError: If an argument is out of range.
    """
    if len(origin) != 2:
        raise ConfigError(f"origin={origin!r} must be (north, east)")
    start = np.array([_number(f"origin[{i}]", v, "m") for i, v in enumerate(origin)])
    heading = deg_to_rad(_number("heading_deg", heading_deg, "deg"), name="heading_deg")
    length, spacing = check_raster_size(line_length_m, line_spacing_m, n_lines)
    if first_turn not in ("starboard", "port"):
        raise ConfigError(f"first_turn={first_turn!r}: use 'starboard' or 'port'")
    along = unit_vector(heading)
    port = left_normal(along)
    side = -port if first_turn == "starboard" else port
    points: list[FloatArray] = []
    for i in range(n_lines):
        line_start = start + i * spacing * side
        ends = [line_start, line_start + length * along]
        # Odd lines run back against the heading: that is what makes it a lawnmower.
        points.extend(ends if i % 2 == 0 else ends[::-1])
    waypoints = tuple(Waypoint(float(p[0]), float(p[1]), depth_m, speed_mps) for p in points)
    return Mission(name=name, waypoints=waypoints)


def thesis_raster() -> Mission:
    """The thesis's 21-leg raster: the LV's intended track of Fig. 64 at 1.5 m/s.

    The thesis gives the leg count and the LV speed but not the figure's
    dimensions, so the line length and spacing are our assumption: 11 survey
    lines of 200 m, 20 m apart, heading north, first turn to starboard, at the
    5 m depth of Appendix C. Lines of a few hundred metres a few tens of metres
    apart are the scale of a REMUS-class minefield-search raster, and the whole
    track (2400 m, about 27 minutes) fits the thesis's workbench runs.

    Returns:
        The mission: 22 waypoints, 21 legs.
    """
    return raster(
        heading_deg=0.0,
        line_length_m=THESIS_RASTER_LINE_LENGTH_M,
        line_spacing_m=THESIS_RASTER_LINE_SPACING_M,
        n_lines=THESIS_RASTER_LINES,
        depth_m=THESIS_RASTER_DEPTH_M,
        speed_mps=THESIS_RASTER_SPEED_MPS,
        first_turn="starboard",
        name="thesis_raster",
    )

"""Missions: the track a vehicle is told to follow, as waypoints in the local NED frame.

A mission is a name and one or more waypoints ``(north, east)`` in metres with a
depth and the speed to hold on the way there (the records are :mod:`sim.waypoints`',
re-exported here). Missions come from TOML files
(:func:`load_mission`), from already-parsed mappings (:func:`mission_from_mapping`)
or from the lawnmower generator (:func:`raster`). Every value is checked where it
enters, so a bad file fails with a message naming the key and where it is.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

import numpy as np

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.frames import FloatArray, deg_to_rad, left_normal, unit_vector
from coopnav.io.configfile import load_toml
from sim.waypoints import Mission, Waypoint, number

# The records are sim.waypoints'; importers take them from here too.
__all__ = ["MISSIONS_DIR", "MISSION_KEYS", "THESIS_RASTER_DEPTH_M", "THESIS_RASTER_LINES",
           "THESIS_RASTER_LINE_LENGTH_M", "THESIS_RASTER_LINE_SPACING_M", "THESIS_RASTER_SPEED_MPS",
           "WAYPOINT_KEYS", "Mission", "Turn", "Waypoint", "check_raster_size", "load_mission",
           "mission_from_mapping", "mission_to_toml", "raster", "thesis_raster"]  # fmt: skip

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
    length = validate.positive("line_length_m", number("line_length_m", line_length_m, "m"), "m", limits.DISTANCE_M)
    spacing = validate.positive("line_spacing_m", number("line_spacing_m", line_spacing_m, "m"), "m", limits.DISTANCE_M)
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
    start = np.array([number(f"origin[{i}]", v, "m") for i, v in enumerate(origin)])
    heading = deg_to_rad(number("heading_deg", heading_deg, "deg"), name="heading_deg")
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

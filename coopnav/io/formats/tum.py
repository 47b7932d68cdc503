"""TUM trajectories (``timestamp tx ty tz qx qy qz qw``), the format ``evo_ape tum`` scores.

Frame: written in ENU, as ROS (REP 103) and evo users expect: ``tx`` is east,
``ty`` north, ``tz`` up (minus the depth), and the orientation is the yaw about
``z`` up, counter-clockwise from east, ``yaw = pi/2 - heading``; roll and pitch
are 0 (coopnav's vehicles are planar plus depth), so ``qz = sin(yaw/2)``,
``qw = cos(yaw/2)``. Reading inverts that (``north = ty``, ``east = tx``,
``depth = -tz``, heading from the quaternion's yaw); any roll or pitch in the
file is ignored. Numbers are written with ``repr`` (exact in float64); a pose
read back differs only by the trigonometry's rounding of the heading.

A file holds one vehicle; lines starting with ``#`` are comments. A bad line
stops reading with one line naming ``file:line`` and the fix.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path

from coopnav.errors import LogFormatError
from coopnav.frames import wrap_scalar
from coopnav.io.atomic import atomic_write_text
from coopnav.io.inputs import check_input, os_error_message, read_input_text
from coopnav.messages import GroundTruth, NavSample

TUM_SUFFIX = ".tum"
#: Fields of a TUM line: the time, a translation and a quaternion.
_FIELDS = 8
_QUARTER_TURN = math.pi / 2.0
#: A quaternion shorter than this has no direction to normalise to (far below any written one,
#: whose norm is 1 to the 7 decimals the shortest tools print).
_MIN_QUATERNION_NORM = 1e-6


def tum_line(t: float, north: float, east: float, depth: float, heading: float) -> str:
    """One pose as a TUM line (ENU, see the module docstring), without its newline.

    Args:
        t: Time (s).
        north: North (m).
        east: East (m).
        depth: Depth (m, positive down).
        heading: Heading (rad from north toward east).

    Returns:
        The line.
    """
    half_yaw = (_QUARTER_TURN - heading) / 2.0
    # 0.0 - x, not -x: a zero depth is written as 0.0, not -0.0.
    values = (t, east, north, 0.0 - depth, 0.0, 0.0, math.sin(half_yaw), math.cos(half_yaw))
    return " ".join(repr(float(v)) for v in values)


def format_tum(track: Iterable[NavSample | GroundTruth]) -> str:
    """One vehicle's track as TUM text, in time order.

    Args:
        track: Its DR samples or its truth.

    Returns:
        The text, one line per pose.
    """
    poses = sorted(track, key=lambda p: p.t)
    return "".join(tum_line(p.t, p.north, p.east, p.depth, p.heading) + "\n" for p in poses)


def write_tum(path: str | Path, track: Iterable[NavSample | GroundTruth]) -> Path:
    """Write one vehicle's track as a TUM file, atomically.

    Args:
        path: The destination.
        track: Its DR samples or its truth.

    Returns:
        The path written.

    Raises:
        OutputError: If it cannot be written.
    """
    return atomic_write_text(path, format_tum(track))


def _values(fields: Sequence[str], where: str) -> list[float]:
    if len(fields) != _FIELDS:
        raise LogFormatError(
            f"{where}: {len(fields)} fields, expected {_FIELDS} (timestamp tx ty tz qx qy qz qw); "
            "the line is truncated or damaged"
        )
    values: list[float] = []
    for text in fields:
        try:
            value = float(text)
        except ValueError:
            raise LogFormatError(f"{where}: {text[:40]!r} is not a number; repair or remove the line") from None
        if not math.isfinite(value):
            raise LogFormatError(f"{where}: {text!r} is not finite; repair or remove the line")
        values.append(value)
    return values


def parse_tum(text: str, source: str, vehicle: str) -> list[GroundTruth]:
    """Parse a TUM file's text as one vehicle's truth.

    Args:
        text: The text.
        source: The file's name, for messages.
        vehicle: The vehicle it belongs to.

    Returns:
        The truth, in file order.

    Raises:
        LogFormatError: At the first bad line.
    """
    out: list[GroundTruth] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source}:{number}"
        t, tx, ty, tz, qx, qy, qz, qw = _values(line.split(), where)
        norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if norm < _MIN_QUATERNION_NORM:
            raise LogFormatError(f"{where}: the quaternion ({qx}, {qy}, {qz}, {qw}) is zero; give a unit quaternion")
        # Yaw of a (not necessarily unit) quaternion, ZYX convention; atan2 is scale-free.
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), (qw * qw + qx * qx) - (qy * qy + qz * qz))
        out.append(GroundTruth(t, vehicle, ty, tx, 0.0 - tz, wrap_scalar(_QUARTER_TURN - yaw)))
    return out


def read_tum(path: str | Path, vehicle: str) -> list[GroundTruth]:
    """Read a TUM file through the input door (:mod:`coopnav.io.inputs`) as one vehicle's truth.

    Args:
        path: The file.
        vehicle: The vehicle it belongs to.

    Returns:
        The truth, in file order.

    Raises:
        LogFormatError: If the file cannot be read or a line is bad.
    """
    return parse_tum(read_input_text(path, "TUM trajectory", LogFormatError), str(path), vehicle)


def read_tum_directory(path: str | Path) -> list[GroundTruth]:
    """Read every ``<vehicle>.tum`` file of a directory as that vehicle's truth.

    Args:
        path: The directory.

    Returns:
        The truth of every vehicle, file by file (files sorted by name).

    Raises:
        LogFormatError: If the directory holds no ``.tum`` file, or one cannot be read.
    """
    directory = check_input(path, "TUM directory", LogFormatError, directory=True)
    try:
        files = sorted(p for p in directory.iterdir() if p.suffix.lower() == TUM_SUFFIX)
    except OSError as exc:
        raise LogFormatError(os_error_message(directory, "TUM directory", exc)) from None
    if not files:
        raise LogFormatError(f"{directory}: no {TUM_SUFFIX} files in the directory; give <vehicle>.tum files")
    return [g for f in files for g in read_tum(f, f.stem)]

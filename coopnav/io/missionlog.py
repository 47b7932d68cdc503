"""The mission log: coopnav's record of a mission, as JSON Lines.

Format (version 1), UTF-8 (a leading byte-order mark is ignored), one JSON object a line (lines
end at newlines):

* line 1, the header: ``{"format": "coopnav-missionlog", "version": 1, "metadata": {...}}``;
  the metadata is free-form (the simulator stores its scenario, seed and each
  vehicle's DR error rate there); a log with fixed beacons adds ``"beacons":
  {"bcn1": {"north": 120.5, "east": -40.0, "depth": 30.0, "sigma_m": 0.5}}``, the
  topic map's ``[beacons]`` tables (NED; :mod:`coopnav.io.bags.beacons`);
* every further line, one record: ``{"type": "<RecordName>", <its fields>}``, where
  the name is one of the :mod:`coopnav.messages` classes (``NavSample``,
  ``GroundTruth``, ``RangeMeasurement``, ``StatusReport``, ``StatusRequest``,
  ``WaypointCommand``, ``CommsEvent``, ``RelativeEstimate``) and the fields are
  its attributes (tuples as JSON arrays, times in seconds, NED metres, radians).

Records appear in the order they happened. Floats are written with Python's
shortest round-trip repr, so equal inputs give byte-identical logs. A log is
written (:class:`coopnav.io.missionlog_writer.MissionLogWriter`) to a temporary file and
renamed into place when complete. (ROS bags are the log format of record; this stays as
the simple text form.)
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from coopnav.errors import ConfigError, CoopnavError, LogFormatError, MessageError
from coopnav.io.configfile import from_mapping
from coopnav.io.duplicates import screen_duplicates
from coopnav.io.inputs import UTF8_BOM, decode_line, read_input_bytes
from coopnav.io.parsing import parse_json
from coopnav.io.report import ReadReport, Rejections
from coopnav.io.screen import RecordRejectedError, range_rejection, stamp_rejection
from coopnav.messages import (
    CommsEvent,
    GroundTruth,
    Message,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
    StatusRequest,
    WaypointCommand,
)

if TYPE_CHECKING:
    from coopnav.io.bags.beacons import Beacon

FORMAT = "coopnav-missionlog"
VERSION = 1
#: The header's key of the fixed beacons (absent without any).
BEACONS_KEY = "beacons"
RECORD_TYPES: dict[str, type[Any]] = {
    cls.__name__: cls
    for cls in (
        NavSample,
        GroundTruth,
        RangeMeasurement,
        StatusReport,
        StatusRequest,
        WaypointCommand,
        CommsEvent,
        RelativeEstimate,
    )
}
#: The source a JSONL line that is no record at all (not an object, no known type) is counted under.
UNREADABLE = "unreadable"
_MIXED_FIX = "write one NavSample (and GroundTruth) stream per vehicle into the log"
T = TypeVar("T")


def record_to_json(record: Message) -> str:
    """One record as its JSON line (without the newline).

    Args:
        record: A message record.

    Returns:
        The JSON text.
    """
    fields = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
    return json.dumps({"type": type(record).__name__, **fields}, separators=(",", ":"), allow_nan=False)


def record_from_json(line: str, where: str) -> Message:
    """Parse one record line.

    Args:
        line: The JSON text.
        where: ``file:line`` for error messages.

    Returns:
        The record.

    Raises:
        RecordRejectedError: If the line is JSON but not a record coopnav can use (its
            reason is counted by :func:`read_mission_log`).
        LogFormatError: If the line is not JSON.
    """
    obj = parse_json(line, where, source="log")
    if not isinstance(obj, dict) or "type" not in obj:
        raise RecordRejectedError(f"{where}: a record must be a JSON object with a 'type'", "not_a_record", UNREADABLE)
    name = obj.pop("type")
    cls = RECORD_TYPES.get(name) if isinstance(name, str) else None
    if cls is None:
        known = sorted(RECORD_TYPES)
        raise RecordRejectedError(f"{where}: unknown record type {name!r}; known: {known}", "unknown_type", UNREADABLE)
    if cls is RangeMeasurement:
        _screen_range(obj, where)
    try:
        # The same checks as a config table: known fields, right types, valid values.
        record: Message = from_mapping(cls, obj, name)
    except MessageError as exc:
        raise RecordRejectedError(f"{where}: {exc}", "invalid", name) from None
    except CoopnavError as exc:
        raise RecordRejectedError(f"{where}: {exc}", "malformed", name) from None
    return record


def _screen_range(obj: Mapping[str, Any], where: str) -> None:
    """Apply a bag range's limits to a range line (mistyped fields are left to :func:`from_mapping`)."""
    value, src, dst = obj.get("range_m"), obj.get("src"), obj.get("dst")
    if isinstance(value, int | float) and not isinstance(value, bool) and isinstance(src, str) and isinstance(dst, str):
        rejection = range_rejection(float(value), src, dst)
        if rejection is not None:
            raise RecordRejectedError(
                f"{where}: RangeMeasurement: {rejection.detail}", rejection.reason, "RangeMeasurement"
            )


@dataclass(frozen=True, slots=True)
class JsonlLog:
    """A JSONL mission log read into memory, in file order (:func:`coopnav.io.log.read_log` sorts it).

    Attributes:
        metadata: The header's metadata.
        records: Every usable record, in file order.
        report: The lines rejected, by record type and reason (``out_of_order``
            is left to :func:`coopnav.io.log.read_log`, which sorts).
        beacons: The fixed beacons of the header.
    """

    metadata: Mapping[str, Any]
    records: tuple[Message, ...]
    report: ReadReport = dataclasses.field(default_factory=ReadReport)
    beacons: tuple[Beacon, ...] = ()

    def of_type(self, cls: type[T]) -> list[T]:
        """The records of one type, in file order.

        Args:
            cls: A record class, e.g. ``RangeMeasurement``.

        Returns:
            The matching records.
        """
        return [r for r in self.records if isinstance(r, cls)]


def read_mission_log(path: str | Path) -> JsonlLog:
    """Read a mission log, screening every record as a bag's reader does.

    A line that is no usable record (not JSON, no known type, a missing or
    mistyped field, a value no sensor gives, a range beyond the bag limits, a
    stamp a bag cannot hold) is rejected and counted in the report with its
    line number, as are copies of one stamp (:mod:`coopnav.io.duplicates`).

    Args:
        path: The ``.jsonl`` file.

    Returns:
        The log.

    Raises:
        LogFormatError: If the path is not a readable regular file (see
            :mod:`coopnav.io.inputs`), the file is not a mission log (its header
            line is not UTF-8 or JSON; a leading byte-order mark is dropped), no
            record in it is usable, or two sources are mixed in one vehicle's DR.
            A record line that is not UTF-8 or JSON (:mod:`coopnav.io.parsing`:
            nested too deep, an integer too long) is rejected and counted.
    """
    p = Path(path)
    # JSON Lines end lines at "\n" only (a "\r" before it is JSON whitespace): str.splitlines would
    # also split at U+2028, U+0085 and the like, which may sit raw inside a JSON string. Lines are
    # decoded one by one (a "\n" byte is never part of a longer UTF-8 character), so a stray byte
    # costs its line, counted like any line that is not JSON, not the whole log.
    lines = read_input_bytes(p, "", LogFormatError).removeprefix(UTF8_BOM).split(b"\n")
    if lines[-1] == b"":
        lines.pop()  # the newline that ends the last line
    if not lines:
        raise LogFormatError(f"{p}: empty file; a mission log starts with a header line")
    try:
        header = parse_json(decode_line(lines[0], f"{p}:1", LogFormatError), f"{p}:1", source="log")
    except LogFormatError:
        if FORMAT.encode() in lines[0]:
            raise  # a damaged mission log, not some other file: say what is wrong with it
        header = None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise LogFormatError(f"{p}:1: not a coopnav mission log (no {FORMAT!r} header)")
    if header.get("version") != VERSION:
        raise LogFormatError(f"{p}:1: mission log version {header.get('version')!r}; this coopnav reads {VERSION}")
    metadata = header.get("metadata", {})
    if not isinstance(metadata, dict):
        raise LogFormatError(f"{p}:1: the header's metadata must be a JSON object, got {type(metadata).__name__}")
    beacons = _beacons(header.get(BEACONS_KEY, {}), f"{p}:1")
    records, report = _screened(p, lines)
    return JsonlLog(metadata, records, report, beacons)


def _beacons(table: object, where: str) -> tuple[Beacon, ...]:
    """The header's beacons, checked as a topic map's are.

    Raises:
        LogFormatError: Naming the beacon and what is wrong with it.
    """
    # Imported here: coopnav.io.bags reads into coopnav.io.log, which reads this module.
    from coopnav.io.bags.beacons import beacons_from_mapping  # noqa: PLC0415

    try:
        return beacons_from_mapping(table, f"{where}: the header's {BEACONS_KEY}")
    except ConfigError as exc:
        raise LogFormatError(str(exc)) from None


def _screened(path: Path, lines: list[bytes]) -> tuple[tuple[Message, ...], ReadReport]:
    """The usable records of a log's lines (undecoded) after the header, and what was rejected."""
    rejections = Rejections()
    kept: list[Message] = []
    at: list[int] = []
    first = ""
    n_lines = 0
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        n_lines += 1
        where = f"{path}:{i}"
        try:
            record = record_from_json(decode_line(line, where, LogFormatError), where)
        except RecordRejectedError as exc:
            rejections.add(exc.source, exc.reason, _detail(exc, where), i)
            first = first or str(exc)
            continue
        except LogFormatError as exc:  # not JSON at all (nor UTF-8, or nested too deep)
            rejections.add(UNREADABLE, "not_json", _detail(exc, where), i)
            first = first or str(exc)
            continue
        rejection = stamp_rejection(record)
        if rejection is not None:
            rejections.add(type(record).__name__, rejection.reason, rejection.detail, i)
            first = first or f"{where}: {rejection.detail}"
            continue
        kept.append(record)
        at.append(i)
    keep = screen_duplicates(kept, [type(r).__name__ for r in kept], rejections, path, _MIXED_FIX, at)
    records = tuple(r for r, k in zip(kept, keep, strict=True) if k)
    if n_lines and not records:
        first = first or next(iter(rejections.first.values()), "")
        reasons = ", ".join(f"{n} {reason}" for reason, n in rejections.by_reason().items())
        raise LogFormatError(f"{path}: none of its {n_lines} records is usable ({reasons}); first: {first}")
    report = ReadReport(
        rejected=rejections.rejected(), at_lines=rejections.at_lines(), first_rejection=dict(rejections.first)
    )
    return records, report


def _detail(exc: Exception, where: str) -> str:
    # The report names the lines already: keep the message without its "file:line: ".
    return str(exc).removeprefix(f"{where}: ")


def iter_lines(log: JsonlLog) -> Iterator[str]:
    """The records of a log as JSON lines (for diffing and re-writing).

    Args:
        log: The log.

    Yields:
        One JSON line per record.
    """
    for record in log.records:
        yield record_to_json(record)

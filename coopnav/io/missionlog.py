"""The mission log: coopnav's record of a mission, as JSON Lines.

Format (version 1), UTF-8 (a leading byte-order mark is ignored), one JSON object a line (lines
end at newlines):

* line 1, the header: ``{"format": "coopnav-missionlog", "version": 1, "metadata": {...}}``;
  the metadata is free-form (the simulator stores its scenario, seed and each
  vehicle's DR error rate there);
* every further line, one record: ``{"type": "<RecordName>", <its fields>}``, where
  the name is one of the :mod:`coopnav.messages` classes (``NavSample``,
  ``GroundTruth``, ``RangeMeasurement``, ``StatusReport``, ``StatusRequest``,
  ``WaypointCommand``, ``CommsEvent``, ``RelativeEstimate``) and the fields are
  its attributes (tuples as JSON arrays, times in seconds, NED metres, radians).

Records appear in the order they happened. Floats are written with Python's
shortest round-trip repr, so equal inputs give byte-identical logs. A log is
written to a temporary file and renamed into place when complete. (ROS bags
become the log format of record in a later release; this stays as the simple
text form.)
"""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any, TypeVar

from coopnav.errors import CoopnavError, LogFormatError
from coopnav.io.atomic import atomic_write_text, output_error
from coopnav.io.configfile import from_mapping
from coopnav.io.inputs import read_input_text
from coopnav.io.parsing import parse_json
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

FORMAT = "coopnav-missionlog"
VERSION = 1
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
        LogFormatError: If the line is not a valid record.
    """
    obj = parse_json(line, where, source="log")
    if not isinstance(obj, dict) or "type" not in obj:
        raise LogFormatError(f"{where}: a record must be a JSON object with a 'type'")
    name = obj.pop("type")
    cls = RECORD_TYPES.get(name) if isinstance(name, str) else None
    if cls is None:
        raise LogFormatError(f"{where}: unknown record type {name!r}; known: {sorted(RECORD_TYPES)}")
    try:
        # The same checks as a config table: known fields, right types, valid values.
        record: Message = from_mapping(cls, obj, name)
    except CoopnavError as exc:
        raise LogFormatError(f"{where}: {exc}") from None
    return record


@dataclass(frozen=True, slots=True)
class JsonlLog:
    """A JSONL mission log read into memory, in file order (:func:`coopnav.io.log.read_log` sorts it).

    Attributes:
        metadata: The header's metadata.
        records: Every record, in file order.
    """

    metadata: Mapping[str, Any]
    records: tuple[Message, ...]

    def of_type(self, cls: type[T]) -> list[T]:
        """The records of one type, in file order.

        Args:
            cls: A record class, e.g. ``RangeMeasurement``.

        Returns:
            The matching records.
        """
        return [r for r in self.records if isinstance(r, cls)]


def read_mission_log(path: str | Path) -> JsonlLog:
    """Read a mission log, validating every record.

    Args:
        path: The ``.jsonl`` file.

    Returns:
        The log.

    Raises:
        LogFormatError: If the path is not a readable regular file (see
            :mod:`coopnav.io.inputs`), the file is not UTF-8 (a leading byte-order
            mark is dropped) or not a mission log, or a record is invalid.
    """
    p = Path(path)
    # JSON Lines end lines at "\n" only (a "\r" before it is JSON whitespace): str.splitlines would
    # also split at U+2028, U+0085 and the like, which may sit raw inside a JSON string.
    lines = read_input_text(p, "", LogFormatError).split("\n")
    if lines[-1] == "":
        lines.pop()  # the newline that ends the last line
    if not lines:
        raise LogFormatError(f"{p}: empty file; a mission log starts with a header line")
    try:
        header = parse_json(lines[0], f"{p}:1", source="log")
    except LogFormatError:
        if FORMAT in lines[0]:
            raise  # a damaged mission log, not some other file: say what is wrong with it
        header = None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise LogFormatError(f"{p}:1: not a coopnav mission log (no {FORMAT!r} header)")
    if header.get("version") != VERSION:
        raise LogFormatError(f"{p}:1: mission log version {header.get('version')!r}; this coopnav reads {VERSION}")
    records = tuple(record_from_json(line, f"{p}:{i}") for i, line in enumerate(lines[1:], start=2) if line.strip())
    metadata = header.get("metadata", {})
    if not isinstance(metadata, dict):
        raise LogFormatError(f"{p}:1: the header's metadata must be a JSON object, got {type(metadata).__name__}")
    return JsonlLog(metadata, records)


class MissionLogWriter:
    """Stream records into a mission log that appears only when complete.

    Use as a context manager. Records go to a temporary body file as they come;
    ``metadata`` may be added to until the end (a simulator knows each vehicle's
    DR error rate only then). On a clean exit the header and the body are joined
    into a temporary file beside the destination, which is renamed into place;
    if the block raises, nothing is left behind.

    Attributes:
        path: The destination.
        metadata: The header's metadata (JSON-serialisable), still editable.
        count: Records written so far.
    """

    def __init__(self, path: str | Path, metadata: Mapping[str, Any]) -> None:
        """Open the temporary body file beside ``path``.

        Args:
            path: The destination ``.jsonl`` file.
            metadata: Initial metadata for the header.

        Raises:
            OutputError: If the destination directory cannot be written.
        """
        self.path = Path(path)
        self.metadata: dict[str, Any] = dict(metadata)
        self.count = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # Closed in __exit__: the writer is itself the context manager.
            self._body: IO[str] = tempfile.TemporaryFile(  # noqa: SIM115
                "w+", encoding="utf-8", newline="\n", dir=self.path.parent
            )
        except OSError as exc:
            raise output_error(self.path, exc) from exc

    def write(self, record: Message) -> None:
        """Append one record.

        Args:
            record: The record.
        """
        self._body.write(record_to_json(record) + "\n")
        self.count += 1

    def __enter__(self) -> MissionLogWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if exc_type is None:
                header = {"format": FORMAT, "version": VERSION, "metadata": self.metadata}
                self._body.seek(0)
                buf = io.StringIO()
                buf.write(json.dumps(header, separators=(",", ":"), allow_nan=False) + "\n")
                shutil.copyfileobj(self._body, buf)
                atomic_write_text(self.path, buf.getvalue())
        finally:
            self._body.close()


def iter_lines(log: JsonlLog) -> Iterator[str]:
    """The records of a log as JSON lines (for diffing and re-writing).

    Args:
        log: The log.

    Yields:
        One JSON line per record.
    """
    for record in log.records:
        yield record_to_json(record)

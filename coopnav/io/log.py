"""Any mission log, read into one format-neutral record: a ROS bag, coopnav's JSONL log or a PyFG file.

:func:`read_log` picks the reader from the path and returns a :class:`MissionLog`
(time-ordered records, metadata and a :class:`~coopnav.io.report.ReadReport` of
what was repaired or rejected) whatever the format; both readers screen every
record with the same checks (:mod:`coopnav.io.screen`, :mod:`coopnav.io.duplicates`).
The format packages sit below this module: :mod:`coopnav.io.bags` builds these
types, and this module dispatches to it and to :mod:`coopnav.io.missionlog`.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from coopnav.errors import LogFormatError
from coopnav.io.formats.pyfg import PYFG_SUFFIX
from coopnav.io.inputs import check_input, is_directory
from coopnav.io.missionlog import read_mission_log
from coopnav.io.report import ReadReport
from coopnav.io.screen import record_time
from coopnav.messages import Message

if TYPE_CHECKING:
    from coopnav.io.bags.beacons import Beacon
    from coopnav.io.bags.topicmap import TopicMap

__all__ = ["JSONL_SUFFIX", "MissionLog", "ReadReport", "read_log", "record_time"]
T = TypeVar("T")

#: The suffix of coopnav's JSONL mission log; any other path is read as a bag.
JSONL_SUFFIX = ".jsonl"


@dataclass(frozen=True, slots=True)
class MissionLog:
    """A mission log read into memory, from any of the formats :func:`read_log` takes.

    Attributes:
        path: The log.
        metadata: Its metadata (the simulator puts its scenario there).
        records: Every record, sorted by the time it entered the log (``t``, or
            ``t_received`` for status reports and requests); records with the
            same time keep the order the log stored them in.
        topic_map: The map the bag was read with (``None`` for a JSONL log).
        report: What was sorted, rejected and ignored.
        beacons: The fixed beacons the log carries: its topic map's, or a JSONL log's header's.
    """

    path: Path
    metadata: Mapping[str, Any]
    records: tuple[Message, ...]
    topic_map: TopicMap | None
    report: ReadReport
    beacons: tuple[Beacon, ...] = ()

    def of_type(self, cls: type[T]) -> list[T]:
        """The records of one type, in time order.

        Args:
            cls: A record class, e.g. ``RangeMeasurement``.

        Returns:
            The matching records.
        """
        return [r for r in self.records if isinstance(r, cls)]


def check_log(path: str | Path) -> Path:
    """Check a log's path through the input door (:mod:`coopnav.io.inputs`) without reading the log.

    For a command that must know its inputs are sound before it claims its
    outputs (a symlink loop or an over-long name refused as such, not met while
    comparing paths). :func:`read_log` runs the same check.

    Args:
        path: As for :func:`read_log`.

    Returns:
        The path.

    Raises:
        LogFormatError: If the path names no log coopnav reads, or one the door refuses
            (a ``BagError`` for bags).
    """
    # Imported here: coopnav.io.bags builds this module's types, so a top-level import would be circular.
    from coopnav.io.bags.bagfile import BagError, bag_format, locate  # noqa: PLC0415

    p = Path(path)
    if p.suffix.lower() in (JSONL_SUFFIX, PYFG_SUFFIX):
        return check_input(p, "", LogFormatError)
    if bag_format(p) is None and not is_directory(p, BagError):
        raise BagError(f"{p}: not a log coopnav reads; use a .bag, .db3, .mcap, ROS2 bag directory, .jsonl or .pyfg")
    locate(p)
    return p


def read_log(path: str | Path, topic_map: TopicMap | None = None) -> MissionLog:
    """Read any mission log: a ROS bag, a coopnav JSONL mission log or a PyFG factor graph.

    A ``.jsonl`` file is read with :func:`coopnav.io.missionlog.read_mission_log`
    (which rejects and counts bad records as a bag's reader does) and sorted by
    time like a bag (the report counts what was out of order, under the record
    type); a ``.pyfg`` file with :func:`coopnav.io.formats.pyfg_log.read_pyfg_log`
    (its landmark priors as the log's fixed beacons); anything else is a bag
    (:func:`coopnav.io.bags.read_bag`).

    Args:
        path: The log.
        topic_map: For a bag without an embedded map; refused for a JSONL log.

    Returns:
        The log.

    Raises:
        LogFormatError: If the log cannot be read (a ``BagError`` for bags).
    """
    # Imported here: coopnav.io.bags builds this module's types, so a top-level import would be circular.
    from coopnav.io.bags.bagfile import BagError  # noqa: PLC0415
    from coopnav.io.bags.reader import read_bag  # noqa: PLC0415

    p = check_log(path)
    suffix = p.suffix.lower()
    if suffix not in (JSONL_SUFFIX, PYFG_SUFFIX):
        return read_bag(p, topic_map)
    if topic_map is not None:
        what = "a JSONL mission log" if suffix == JSONL_SUFFIX else "a PyFG file"
        raise BagError(
            f"{p}: {what} carries its own record types, so no topic map applies; "
            "a topic map applies only to bags, so drop it"
        )
    if suffix == PYFG_SUFFIX:
        # Imported here: the PyFG reader builds this module's types, like the bag reader.
        from coopnav.io.formats.pyfg_log import read_pyfg_log  # noqa: PLC0415

        return read_pyfg_log(p)
    log = read_mission_log(p)
    late: Counter[str] = Counter()
    last: dict[str, float] = {}
    for record in log.records:
        name, t = type(record).__name__, record_time(record)
        if t < last.get(name, t):
            late[name] += 1
        last[name] = max(t, last.get(name, t))
    records = sorted(log.records, key=record_time)  # stable: ties keep file order
    report = dataclasses.replace(log.report, out_of_order=dict(late))
    return MissionLog(p, log.metadata, tuple(records), None, report, log.beacons)

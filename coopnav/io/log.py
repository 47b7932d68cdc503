"""Any mission log, read into one format-neutral record: a ROS bag or coopnav's JSONL log.

:func:`read_log` picks the reader from the path and returns a :class:`MissionLog`
(time-ordered records, metadata and a :class:`ReadReport` of what was repaired
or rejected) whatever the format. The format packages sit below this module:
:mod:`coopnav.io.bags` builds these types, and this module dispatches to it and
to :mod:`coopnav.io.missionlog`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from coopnav.io.inputs import is_directory
from coopnav.io.missionlog import read_mission_log
from coopnav.messages import Message, StatusReport, StatusRequest

if TYPE_CHECKING:
    from coopnav.io.bags.topicmap import TopicMap

T = TypeVar("T")

#: The suffix of coopnav's JSONL mission log; any other path is read as a bag.
JSONL_SUFFIX = ".jsonl"


def record_time(record: Message) -> float:
    """The time a record entered the log (its bag time), by which every log is sorted.

    Args:
        record: A coopnav record.

    Returns:
        ``t_received`` for status reports and requests, ``t`` otherwise.
    """
    if isinstance(record, StatusReport | StatusRequest):
        return record.t_received
    return record.t


@dataclass(frozen=True, slots=True)
class ReadReport:
    """What a reader repaired, rejected and ignored: nothing is dropped silently.

    Attributes:
        out_of_order: Topic to the number of records whose time went backwards
            there (the records were sorted by time).
        rejected: Topic to reason to the number of messages coopnav could not use
            (ranges: ``not_finite``, ``negative``, ``absurd``, ``unknown_modem``,
            ``self_range``; any record: ``invalid``, a value no sensor gives).
        unknown_topics: Topic to type, for the topics the map gives no role (ignored).
        frames: Odometry topic to the convention its messages were read in
            (``"ned"``, ``"enu"``, or ``"ned+enu"`` if it mixes them).
        unstamped: Topic to the number of messages with a zero ``header.stamp``,
            which were given their bag time instead.
    """

    out_of_order: Mapping[str, int] = field(default_factory=dict)
    rejected: Mapping[str, Mapping[str, int]] = field(default_factory=dict)
    unknown_topics: Mapping[str, str] = field(default_factory=dict)
    frames: Mapping[str, str] = field(default_factory=dict)
    unstamped: Mapping[str, int] = field(default_factory=dict)

    @property
    def rejected_by_reason(self) -> dict[str, int]:
        """Rejections summed over topics, by reason."""
        out: dict[str, int] = {}
        for reasons in self.rejected.values():
            for reason, n in reasons.items():
                out[reason] = out.get(reason, 0) + n
        return dict(sorted(out.items()))

    @property
    def n_rejected(self) -> int:
        """Messages rejected in all."""
        return sum(self.rejected_by_reason.values())

    @property
    def n_out_of_order(self) -> int:
        """Records that were out of time order in all."""
        return sum(self.out_of_order.values())

    def lines(self) -> list[str]:
        """The report as text, one finding a line (empty if there is nothing to say).

        Returns:
            The lines.
        """
        out = [f"sorted {n} records whose time went backwards on {t}" for t, n in self.out_of_order.items()]
        for topic, reasons in self.rejected.items():
            detail = ", ".join(f"{n} {reason}" for reason, n in sorted(reasons.items()))
            out.append(f"rejected {sum(reasons.values())} messages on {topic} ({detail})")
        out += [f"gave {n} unstamped messages on {t} their bag time" for t, n in self.unstamped.items()]
        if self.unknown_topics:
            out.append(f"ignored {len(self.unknown_topics)} topics with no role: {', '.join(self.unknown_topics)}")
        return out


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
    """

    path: Path
    metadata: Mapping[str, Any]
    records: tuple[Message, ...]
    topic_map: TopicMap | None
    report: ReadReport

    def of_type(self, cls: type[T]) -> list[T]:
        """The records of one type, in time order.

        Args:
            cls: A record class, e.g. ``RangeMeasurement``.

        Returns:
            The matching records.
        """
        return [r for r in self.records if isinstance(r, cls)]


def read_log(path: str | Path, topic_map: TopicMap | None = None) -> MissionLog:
    """Read any mission log: a ROS bag or a coopnav JSONL mission log.

    A ``.jsonl`` file is read with :func:`coopnav.io.missionlog.read_mission_log`
    and sorted by time like a bag (the report counts what was out of order,
    under the record type); anything else is a bag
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
    from coopnav.io.bags.bagfile import BagError, bag_format  # noqa: PLC0415
    from coopnav.io.bags.reader import read_bag  # noqa: PLC0415

    p = Path(path)
    if p.suffix.lower() != JSONL_SUFFIX:
        if bag_format(p) is None and not is_directory(p, BagError):
            raise BagError(f"{p}: not a log coopnav reads; use a .bag, .db3, .mcap, ROS2 bag directory or .jsonl")
        return read_bag(p, topic_map)
    if topic_map is not None:
        raise BagError(
            f"{p}: a JSONL mission log carries its own record types, so no topic map applies; "
            "a topic map applies only to bags, so drop it"
        )
    log = read_mission_log(p)
    late: Counter[str] = Counter()
    last: dict[str, float] = {}
    for record in log.records:
        name, t = type(record).__name__, record_time(record)
        if t < last.get(name, t):
            late[name] += 1
        last[name] = max(t, last.get(name, t))
    records = sorted(log.records, key=record_time)  # stable: ties keep file order
    return MissionLog(p, log.metadata, tuple(records), None, ReadReport(out_of_order=dict(late)))

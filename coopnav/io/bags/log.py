"""What reading a log gives: the records, time-ordered, and what was repaired or rejected."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from coopnav.io.bags.topicmap import TopicMap
from coopnav.messages import Message

T = TypeVar("T")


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
class BagLog:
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

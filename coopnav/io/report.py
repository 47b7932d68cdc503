"""What a reader repaired, rejected and ignored: the one report every log format fills.

:class:`Rejections` is the counter both readers (bags and JSONL logs) add each
rejected record to, by source (a bag topic, or a JSONL record type) and reason
(:data:`coopnav.io.screen.Reason`); :class:`ReadReport` is what they return.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Mapping
from dataclasses import dataclass, field

from coopnav.io.screen import Reason

#: JSONL line numbers a report keeps per source: enough to find the pattern, not a listing.
SHOWN_LINES = 5


def _by_reason(counts: Mapping[str, Mapping[str, int]]) -> dict[str, int]:
    """Source to reason to count, summed over sources, reasons sorted."""
    out: Counter[str] = Counter()
    for reasons in counts.values():
        out.update(reasons)
    return dict(sorted(out.items()))


@dataclass(slots=True)
class Rejections:
    """Rejected records by source and reason, as a reader meets them.

    Attributes:
        counts: Source to reason to count.
        lines: Source to the lowest :data:`SHOWN_LINES` JSONL line numbers rejected there.
        first: Source to the first rejection's one-line detail.
    """

    counts: defaultdict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    lines: defaultdict[str, list[int]] = field(default_factory=lambda: defaultdict(list))
    first: dict[str, str] = field(default_factory=dict)

    def add(self, source: str, reason: Reason, detail: str = "", line: int | None = None) -> bool:
        """Count one rejected record.

        Args:
            source: Its topic or record type.
            reason: Why.
            detail: One line naming the value (kept for the source's first rejection).
            line: Its JSONL line number, if it has one.

        Returns:
            Whether it is the first rejection on ``source`` (worth a warning).
        """
        first = source not in self.counts
        self.counts[source][reason] += 1
        if line is not None:  # the lowest line numbers, whatever order the checks meet them in
            shown = self.lines[source]
            shown.append(line)
            shown.sort()
            del shown[SHOWN_LINES:]
        if detail and source not in self.first:
            self.first[source] = detail
        return first

    def by_reason(self) -> dict[str, int]:
        """Rejections summed over sources, by reason."""
        return _by_reason(self.counts)

    def rejected(self) -> dict[str, dict[str, int]]:
        """Source to reason to count, reasons sorted (for :attr:`ReadReport.rejected`)."""
        return {s: dict(sorted(c.items())) for s, c in self.counts.items() if c}

    def at_lines(self) -> dict[str, tuple[int, ...]]:
        """Source to its first rejected JSONL lines (for :attr:`ReadReport.at_lines`)."""
        return {s: tuple(n) for s, n in self.lines.items() if n}


@dataclass(frozen=True, slots=True)
class ReadReport:
    """What a reader repaired, rejected and ignored: nothing is dropped silently.

    A source is a bag topic, or for a JSONL log the record type (``unreadable``
    for lines that are no record at all).

    Attributes:
        out_of_order: Source to the number of records whose time went backwards
            there (the records were sorted by time).
        rejected: Source to reason (:data:`coopnav.io.screen.Reason`) to the
            number of records coopnav could not use.
        unknown_topics: Topic to type, for the topics the map gives no role (ignored).
        frames: Odometry topic to the convention its messages were read in
            (``"ned"``, ``"enu"``, or ``"ned+enu"`` if it mixes them).
        unstamped: Topic to the number of messages with a zero ``header.stamp``,
            which were given their bag time instead.
        at_lines: JSONL source to the first few line numbers it rejected.
        first_rejection: JSONL source to why its first rejected line was rejected.
        notes: What a format's reader mapped or left out beyond records (a PyFG file's
            landmark priors read as fixed beacons, its loop closures not converted), a line each.
    """

    out_of_order: Mapping[str, int] = field(default_factory=dict)
    rejected: Mapping[str, Mapping[str, int]] = field(default_factory=dict)
    unknown_topics: Mapping[str, str] = field(default_factory=dict)
    frames: Mapping[str, str] = field(default_factory=dict)
    unstamped: Mapping[str, int] = field(default_factory=dict)
    at_lines: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    first_rejection: Mapping[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def rejected_by_reason(self) -> dict[str, int]:
        """Rejections summed over sources, by reason."""
        return _by_reason(self.rejected)

    @property
    def n_rejected(self) -> int:
        """Records rejected in all."""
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
        for source, reasons in self.rejected.items():
            detail = ", ".join(f"{n} {reason}" for reason, n in sorted(reasons.items()))
            at = self.at_lines.get(source)
            if at is None:
                out.append(f"rejected {sum(reasons.values())} messages on {source} ({detail})")
                continue
            more = ", ..." if sum(reasons.values()) > len(at) else ""
            first = self.first_rejection.get(source)
            word = "line" if len(at) == 1 and not more else "lines"
            out.append(
                f"rejected {sum(reasons.values())} {source} lines ({detail}) at {word} "
                f"{', '.join(map(str, at))}{more}" + (f"; first: {first}" if first else "")
            )
        out += [f"gave {n} unstamped messages on {t} their bag time" for t, n in self.unstamped.items()]
        if self.unknown_topics:
            out.append(f"ignored {len(self.unknown_topics)} topics with no role: {', '.join(self.unknown_topics)}")
        return out + list(self.notes)

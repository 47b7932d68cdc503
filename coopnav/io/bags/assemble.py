"""Every topic's rows into one time-ordered log and its report, as the message-by-message reader made them.

The topics are decoded one at a time (:mod:`coopnav.io.bags.columns`, or
message by message), so what the reader reported in bag order is rebuilt here
from each row's bag-order position: rejections are counted in bag order (so the
report lists sources, and gives each source's first detail, as before), out of
order stamps are counted per topic over its records in bag order, and copies of
one stamp are screened with :func:`~coopnav.io.duplicates.screen_duplicates`
over every record in bag order, which is only run when two records share a
stamp and a group (checked on the columns). Records are then made only for
what is asked: :meth:`BagRows.counts` makes none.
"""

from __future__ import annotations

import itertools
import logging
import operator
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from coopnav.bulk import paused_gc
from coopnav.io.bags.columns import TopicRows
from coopnav.io.duplicates import screen_duplicates
from coopnav.io.log import MissionLog, ReadReport
from coopnav.io.report import Rejections
from coopnav.io.screen import Rejection
from coopnav.messages import Message

if TYPE_CHECKING:
    from coopnav.io.bags.topicmap import TopicMap

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Found:
    """What decoding one topic found besides its rows (each with its first bag-order position).

    Attributes:
        rows: The topic's usable records.
        rejected: ``(bag-order position, why)`` of each rejected message.
        frame: ``(conventions its poses were read in, the first message's position)``, for DR and truth.
        unstamped: ``(messages given their bag time, the first one's position)``.
    """

    rows: TopicRows
    rejected: Sequence[tuple[int, Rejection]]
    frame: tuple[frozenset[str], int] | None
    unstamped: tuple[int, int]


@dataclass(frozen=True, slots=True)
class BagRows:
    """A bag read into rows: its report now, its records when asked for.

    Attributes:
        path: The bag.
        metadata: Its metadata.
        topic_map: The map it was read with.
        report: What was sorted, rejected and ignored.
        rows: Each topic's rows.
        order: ``(topic number, row)`` of every kept record, in the log's time order.
    """

    path: Path
    metadata: Mapping[str, Any]
    topic_map: TopicMap
    report: ReadReport
    rows: Sequence[TopicRows]
    order: np.ndarray

    def __len__(self) -> int:
        return len(self.order)

    def counts(self) -> dict[str, int]:
        """Records kept by type name, sorted by name (without making them)."""
        topic, row = self.order[:, 0], self.order[:, 1]
        kept = np.bincount(topic, minlength=len(self.rows))
        found: Counter[str] = Counter()
        for k, r in enumerate(self.rows):
            if not kept[k]:
                continue
            if r.kinds.count(r.kinds[0]) == len(r.kinds):  # one record type on the topic: its kept rows
                found[r.kinds[0]] += int(kept[k])
            else:
                found.update(r.kinds[i] for i in row[topic == k].tolist())
        return dict(sorted(found.items()))

    def records(self) -> tuple[Message, ...]:
        """Every kept record, in time order (made with the cycle collector paused: :mod:`coopnav.bulk`)."""
        with paused_gc():
            made = [r.make() for r in self.rows]
        flat = list(itertools.chain.from_iterable(made))
        bases = np.cumsum([0] + [len(m) for m in made])
        at = (bases[self.order[:, 0]] + self.order[:, 1]).tolist()
        if len(at) < 2:  # itemgetter of one index gives the item itself, of none is refused
            return tuple(flat[i] for i in at)
        # One C call picks every record in time order (half the time of an object array's gather).
        picked: tuple[Message, ...] = operator.itemgetter(*at)(flat)
        return picked

    def log(self) -> MissionLog:
        """The log, its records made."""
        return MissionLog(self.path, self.metadata, self.records(), self.topic_map, self.report, self.topic_map.beacons)


def _first_late(t: np.ndarray, index: np.ndarray) -> tuple[int, int]:
    """How many times ``t`` goes below its running maximum, and the bag-order position of the first."""
    if len(t) < 2:
        return 0, -1
    late = t[1:] < np.maximum.accumulate(t)[:-1]
    return int(late.sum()), int(index[1:][np.argmax(late)]) if late.any() else -1


def _has_copies(rows: Sequence[TopicRows]) -> bool:
    """Whether two records of one duplicate group share a time (so copies must be screened)."""
    ids: dict[tuple[str, str, str], int] = {}

    def numbers(groups: Sequence[tuple[str, str, str] | None]) -> np.ndarray:
        # A DR or truth topic: one vehicle's one type. count() runs in C and finds each row the first's
        # object at once (set() would hash every row's tuple: 100x slower on a 6 h DR topic).
        if groups.count(groups[0]) == len(groups):
            g = groups[0]
            return np.full(len(groups), -1 if g is None else ids.setdefault(g, len(ids)), dtype=np.int64)
        return np.array([-1 if g is None else ids.setdefault(g, len(ids)) for g in groups], dtype=np.int64)

    gid = np.concatenate([numbers(r.groups) for r in rows if r.groups] or [np.zeros(0, dtype=np.int64)])
    t = np.concatenate([r.t for r in rows]) if rows else np.zeros(0)
    screened = gid >= 0
    gid, t = gid[screened], t[screened]
    order = np.lexsort((t, gid))
    same = (np.diff(gid[order]) == 0) & (np.diff(t[order]) == 0)
    return bool(same.any())


def _keep(found: Sequence[Found], rejections: Rejections, path: Path, fix: str) -> list[np.ndarray]:
    """Per topic, which rows survive the screening of copies (counted in ``rejections``)."""
    rows = [f.rows for f in found]
    if not _has_copies(rows):
        return [np.ones(len(r.t), dtype=bool) for r in rows]
    index = np.concatenate([r.index for r in rows])
    topic_of = np.concatenate([np.full(len(r.t), k) for k, r in enumerate(rows)])
    row_of = np.concatenate([np.arange(len(r.t)) for r in rows])
    made = [r.make() for r in rows]
    by_index = np.argsort(index, kind="stable")
    records = [made[topic_of[j]][row_of[j]] for j in by_index.tolist()]
    sources = [rows[topic_of[j]].topic for j in by_index.tolist()]
    kept = np.array(screen_duplicates(records, sources, rejections, path, fix), dtype=bool)
    flags = np.empty(len(index), dtype=bool)
    flags[by_index] = kept
    bounds = np.cumsum([0] + [len(r.t) for r in rows])
    return [flags[bounds[k] : bounds[k + 1]] for k in range(len(rows))]


def assemble(found: Sequence[Found], use_seq: bool, fix: str, path: Path) -> tuple[ReadReport, np.ndarray]:
    """The report and the kept records' order, as the message-by-message reader gave them.

    Args:
        found: Each topic's decoding.
        use_seq: Ties in time are broken by ``header.seq`` (else by bag order).
        fix: The duplicates screen's advice when two sources feed one vehicle.
        path: The bag, for messages.

    Returns:
        The report (but for ``unknown_topics``) and ``(topic number, row)`` of every kept record
        in time order.

    Raises:
        LogFormatError: If two sources are mixed in one vehicle's DR or truth.
    """
    rejections = Rejections()
    events = sorted((i, k, why) for k, f in enumerate(found) for i, why in f.rejected)
    for _, k, why in events:
        topic = found[k].rows.topic
        if rejections.add(topic, why.reason, why.detail):
            logger.warning("%s: first rejected message (%s): %s", topic, why.reason, why.detail)
    late = sorted((first, f.rows.topic, n) for f in found for n, first in [_first_late(f.rows.t, f.rows.index)] if n)
    frames = sorted((f.frame[1], f.rows.topic, "+".join(sorted(f.frame[0]))) for f in found if f.frame is not None)
    unstamped = sorted((f.unstamped[1], f.rows.topic, f.unstamped[0]) for f in found if f.unstamped[0])
    keep = _keep(found, rejections, path, fix)
    parts = [
        (np.full(int(m.sum()), k), np.flatnonzero(m), f.rows.t[m], f.rows.seq[m], f.rows.index[m])
        for k, (f, m) in enumerate(zip(found, keep, strict=True))
    ]
    number, row, t, seq, index = (np.concatenate([p[j] for p in parts]) if parts else np.zeros(0) for j in range(5))
    order = np.lexsort((index, seq, t) if use_seq else (index, t))
    report = ReadReport(
        out_of_order={topic_name: n for _, topic_name, n in late},
        rejected=rejections.rejected(),
        frames={topic_name: text for _, topic_name, text in frames},
        unstamped={topic_name: n for _, topic_name, n in unstamped},
    )
    return report, np.stack([number[order], row[order]], axis=1).astype(np.int64).reshape(-1, 2)

"""One entry point for every log format: ROS bags and coopnav's JSONL mission log."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from coopnav.io.bags.bagfile import BagError, bag_format
from coopnav.io.bags.log import BagLog, ReadReport
from coopnav.io.bags.reader import read_bag
from coopnav.io.bags.records import record_time
from coopnav.io.bags.topicmap import TopicMap
from coopnav.io.missionlog import read_mission_log

JSONL_SUFFIX = ".jsonl"


def read_log(path: str | Path, topic_map: TopicMap | None = None) -> BagLog:
    """Read any mission log: a ROS bag or a coopnav JSONL mission log.

    A ``.jsonl`` file is read with :func:`coopnav.io.missionlog.read_mission_log`
    and sorted by time like a bag (the report counts what was out of order,
    under the record type); anything else is a bag (:func:`read_bag`).

    Args:
        path: The log.
        topic_map: For a bag without an embedded map; refused for a JSONL log.

    Returns:
        The log.

    Raises:
        LogFormatError: If the log cannot be read (a :class:`BagError` for bags).
    """
    p = Path(path)
    if p.suffix.lower() != JSONL_SUFFIX:
        if bag_format(p) is None and not p.is_dir():
            raise BagError(f"{p}: not a log coopnav reads; use a .bag, .db3, .mcap, ROS2 bag directory or .jsonl")
        return read_bag(p, topic_map)
    if topic_map is not None:
        raise BagError(f"{p}: a JSONL mission log names its records itself; a topic map applies only to bags")
    log = read_mission_log(p)
    late: Counter[str] = Counter()
    last: dict[str, float] = {}
    for record in log.records:
        name, t = type(record).__name__, record_time(record)
        if t < last.get(name, t):
            late[name] += 1
        last[name] = max(t, last.get(name, t))
    records = sorted(log.records, key=record_time)  # stable: ties keep file order
    return BagLog(p, log.metadata, tuple(records), None, ReadReport(out_of_order=dict(late)))

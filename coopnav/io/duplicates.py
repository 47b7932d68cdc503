"""Records that share a stamp: exact copies dropped, disagreeing copies never mixed.

A vehicle's DR sample, truth pose or status report, and a range between one
ordered pair, mean one value per stamp. So among records of one type, one
vehicle (or pair) and one stamp (:func:`~coopnav.io.screen.record_time`):

* exact copies (a message logged twice) keep the first and count the others
  as ``duplicate``;
* copies that disagree reject every copy as ``conflicting_stamp``: coopnav
  cannot tell which is right, and mixing them made a track jump between two
  sources every sample;
* if most of a vehicle's DR (or truth) stamps disagree, two sources feed that
  vehicle (two DR publishers on one topic, two streams under one name): the
  log is refused with a :class:`~coopnav.errors.LogFormatError` naming the
  vehicle, where the copies came from and the fix.

Other record types (requests, comms events, waypoints, estimates) may share a
stamp legitimately and are left alone.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from coopnav.errors import LogFormatError
from coopnav.io.report import Rejections
from coopnav.io.screen import Reason, record_time
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, StatusReport

#: Share of a vehicle's DR (or truth) stamps in disagreeing copies beyond which
#: two sources are mixed rather than a glitch here and there: more than half
#: cannot be one faulty message now and then.
MIXED_SOURCES_SHARE = 0.5
_POSE_KINDS = {NavSample: "DR", GroundTruth: "truth"}
_Key = tuple[str, str, str, float]


def dup_key(record: Message) -> _Key | None:
    """The group and stamp copies of a record share (``None`` for types never screened as copies)."""
    if isinstance(record, NavSample | GroundTruth | StatusReport):
        return type(record).__name__, record.vehicle, "", record_time(record)
    if isinstance(record, RangeMeasurement):
        return "RangeMeasurement", record.src, record.dst, record.t
    return None


def screen_duplicates(
    records: Sequence[Message],
    sources: Sequence[str],
    rejections: Rejections,
    where: Path,
    fix: str,
    lines: Sequence[int] | None = None,
) -> list[bool]:
    """Which records to keep, counting the copies dropped and rejected.

    Args:
        records: The records, in any order.
        sources: Each record's topic or record type (where its rejection is counted).
        rejections: The reader's counter.
        where: The log, for the error.
        fix: What to do when two sources feed one vehicle (the error's last words).
        lines: Each record's JSONL line number, if any.

    Returns:
        One flag per record: ``True`` to keep it.

    Raises:
        LogFormatError: If most of a vehicle's DR or truth stamps come in disagreeing copies.
    """
    groups: defaultdict[_Key, list[int]] = defaultdict(list)
    for i, record in enumerate(records):
        key = dup_key(record)
        if key is not None:
            groups[key].append(i)
    keep = [True] * len(records)
    stamps: defaultdict[tuple[str, str], int] = defaultdict(int)
    disputed: defaultdict[tuple[str, str], set[str]] = defaultdict(set)  # the sources of disagreeing copies
    n_disputed: defaultdict[tuple[str, str], int] = defaultdict(int)
    for key, members in groups.items():
        stamps[key[0], key[1]] += 1
        if len(members) == 1:
            continue
        first = records[members[0]]
        agree = all(records[i] == first for i in members[1:])
        n_disputed[key[0], key[1]] += not agree
        for i in members[1:] if agree else members:
            keep[i] = False
            reason: Reason = "duplicate" if agree else "conflicting_stamp"
            detail = f"{len(members)} {key[0]} of {key[1]!r} at t={key[3]!r} s" + (" alike" if agree else " disagree")
            rejections.add(sources[i], reason, detail, None if lines is None else lines[i])
            if not agree:
                disputed[key[0], key[1]].add(sources[i])
    for cls, kind in _POSE_KINDS.items():
        for (name, vehicle), n in sorted(n_disputed.items()):
            if name == cls.__name__ and n > MIXED_SOURCES_SHARE * stamps[name, vehicle]:
                came = ", ".join(sorted(disputed[name, vehicle]))
                raise LogFormatError(
                    f"{where}: {n} of the {stamps[name, vehicle]} {kind} stamps of vehicle {vehicle!r} come in "
                    f"copies that disagree (on {came}), so two sources are mixed; {fix}"
                )
    return keep

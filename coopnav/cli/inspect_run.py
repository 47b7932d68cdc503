"""What ``coopnav inspect`` does (:mod:`coopnav.cli.inspect` defines its arguments)."""

from __future__ import annotations

import argparse
import os
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from rosbags.highlevel import AnyReader

from coopnav.errors import ConfigError, OutputError
from coopnav.io.atomic import atomic_write_text
from coopnav.io.bags import TopicMap, load_topic_map
from coopnav.io.bags.bagfile import open_bag
from coopnav.io.bags.reader import OWN_TOPICS, check_topics, rows_from
from coopnav.io.bags.stamps import from_ns
from coopnav.io.bags.suggest import Suggestion, suggest_topic_map
from coopnav.io.bags.survey import BagSurvey, survey_of
from coopnav.io.bags.topicmap import Role
from coopnav.io.log import JSONL_SUFFIX, read_log, record_time

_SAVE_IT = "Save it (--suggest MAP.toml writes it), check it, then pass --topics MAP.toml"
_UNSCREENED = (
    "stamps, values, modem ids and copies are checked when the log is read; "
    "--screen decodes every message now and reports what reading will sort, repair or reject"
)


def _columns(rows: Sequence[Sequence[str]]) -> list[str]:
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows]


def _seconds(ns: int | None) -> str:
    return "-" if ns is None else f"{from_ns(ns):.3f}"


def _describe(role: Role | None, topic: str) -> str:
    if topic in OWN_TOPICS:
        return "coopnav's own (metadata / topic map)"
    if role is None:
        return "ignored"
    return f"{role.kind} of {role.vehicle}" if role.vehicle else role.kind


def _bag_lines(survey: BagSurvey, tmap: TopicMap | None, source: str) -> list[str]:
    kind = "ROS1 bag" if survey.ros1 else "ROS2 bag"
    span = survey.span_ns
    count = sum(s.count for s in survey.topics)
    when = f"{_seconds(span[0])} .. {_seconds(span[1])} s" if span else "no messages"
    out = [f"{survey.path}: {kind}, {len(survey.topics)} topics, {count} messages, {when}", ""]
    roles = tmap.roles() if tmap is not None else {}
    rows = [("topic", "type", "count", "first_s", "last_s", f"use ({source})")]
    for s in survey.topics:
        use = _describe(roles.get(s.topic), s.topic)
        rows.append((s.topic, s.msgtype, str(s.count), _seconds(s.first_ns), _seconds(s.last_ns), use))
    out += _columns(rows)
    used = [s.topic for s in survey.topics if s.topic in roles]
    ignored = [s.topic for s in survey.topics if s.topic not in roles and s.topic not in OWN_TOPICS]
    out += ["", f"coopnav can use {len(used)} topics: {', '.join(used) or 'none'}"]
    out.append(f"coopnav ignores {len(ignored)} topics: {', '.join(ignored) or 'none'}")
    for topic, frame_id in survey.frame_ids.items():
        out.append(f"{topic}: header.frame_id {frame_id!r}")
    missing = [t for t in roles if t not in survey.types]
    if missing:
        out.append(f"missing from the bag: {', '.join(missing)}")
    return out


def _indexed(survey: BagSurvey, tmap: TopicMap) -> list[str]:
    """What the index says of the mapped topics, and what was not checked (no message decoded)."""
    roles = tmap.roles()
    n = sum(s.count for s in survey.topics if s.topic in roles)
    return [
        f"the map's {len(roles)} topics hold {n} messages (the bag's index; none decoded)",
        f"not screened: {_UNSCREENED}",
    ]


def _screened(reader: AnyReader, path: Path, given: TopicMap | None) -> list[str]:
    """Every mapped message decoded and screened as reading screens it (as columns: no record is made)."""
    rows = rows_from(reader, path, given)
    counts = rows.counts()
    lines = [f"read {len(rows)} records: " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))]
    return lines + (rows.report.lines() or ["nothing sorted, rejected or ignored"])


def _jsonl_lines(path: Path, given: TopicMap | None) -> list[str]:
    log = read_log(path, given)  # which refuses a map: a JSONL log names its record types itself
    counts = Counter(type(r).__name__ for r in log.records)
    times = [record_time(r) for r in log.records]
    when = f"{min(times):.3f} .. {max(times):.3f} s" if times else "no records"
    out = [f"{path}: coopnav JSONL mission log, {len(log.records)} records, {when}", ""]
    out += _columns([("record", "count"), *((name, str(n)) for name, n in sorted(counts.items()))])
    out += ["", *(log.report.lines() or ["nothing sorted or rejected"])]
    return out


def _write_suggestion(path: Path, suggestion: Suggestion) -> None:
    """Write the guessed map to a new file: an existing one may be a map the user has already edited."""
    text = suggestion.to_toml()
    if not text:
        raise ConfigError(f"--suggest {path}: no topic has a type coopnav reads, so there is no map to write")
    if os.path.lexists(path):
        raise OutputError(f"--suggest {path} exists; give a new file name, or remove it to write the guess again")
    atomic_write_text(path, text)


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav inspect``: print the log's survey or its records.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    path: Path = args.log
    # Read (and so checked) whatever the log: a bad --topics is reported, never silently ignored.
    given = load_topic_map(args.topics) if args.topics is not None else None
    if path.suffix.lower() == JSONL_SUFFIX:
        if args.suggest is not None:
            raise ConfigError(f"--suggest is for bags: {path} is a JSONL log, which names its record types itself")
        sys.stdout.write("\n".join(_jsonl_lines(path, given)).rstrip("\n") + "\n")
        return 0
    with open_bag(path) as reader:  # opened once: the survey and the read share its index
        # Modem ids only for a guess (they are read from every range message, all through the bag).
        survey = survey_of(
            reader, path, modem_ids=True if args.suggest is not None else (None if given is None else False)
        )
        tmap, source = (given, str(args.topics)) if given is not None else (survey.embedded_map, "embedded map")
        suggestion = suggest_topic_map(survey.types, survey.modem_ids) if tmap is None or args.suggest else None
        shown = tmap is None  # the guess is what the table shows only when there is no map
        if tmap is None and suggestion is not None:
            tmap, source = suggestion.topic_map, "guessed"
        lines = _bag_lines(survey, tmap, source)
        if shown and suggestion is not None:
            text = suggestion.to_toml()
            lines += ["", f"No topic map: here is a guess. {_SAVE_IT}", ""]
            lines += text.splitlines() if text else ["(no topic has a type coopnav reads)"]
        elif tmap is not None and not [t for t in tmap.roles() if t not in survey.types]:
            check_topics(path, tmap, tmap.roles(), survey.types)  # a mistyped topic is refused either way
            lines += ["", *(_screened(reader, path, given) if args.screen else _indexed(survey, tmap))]
    if args.suggest is not None and suggestion is not None:
        _write_suggestion(args.suggest, suggestion)
        lines += ["", f"wrote the guessed topic map to {args.suggest}: check it, then pass --topics {args.suggest}"]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0

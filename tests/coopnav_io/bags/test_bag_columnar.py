"""The columnar bag reader against the message-by-message one: the same records, bit for bit, and the same report."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from coopnav.io.bags import BagWriter, load_topic_map, msgdefs
from coopnav.io.bags import reader as bag_reader
from coopnav.io.bags.odometry import odometry
from coopnav.io.bags.reader import read_bag, read_bag_rows
from coopnav.io.log import MissionLog
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, StatusReport

FORMATS = ["bag", "db3", "mcap"]
T_EPOCH = 1_722_000_000.25  # epoch stamps are past 2**53 ns: the exact int / int division path
N = 200


def _records(t0: float, rng: np.random.Generator) -> list[Message]:
    out: list[Message] = []
    for k in range(N):
        t = t0 + 0.1 * k + float(rng.uniform(0.0, 1e-3))
        for v, depth in (("lv", 10.0), ("fv", 20.0)):
            north, east = (float(x) for x in rng.normal(0.0, 500.0, 2))
            heading = float(rng.uniform(-math.pi, math.pi))
            out.append(NavSample(t, v, north, east, depth, heading, float(rng.uniform(0.0, 2.0))))
            out.append(GroundTruth(t, v, north + 1.0, east - 1.0, depth, heading))
        if k % 10 == 5:
            out.append(RangeMeasurement(t, "fv", "lv", float(rng.uniform(0.0, 2000.0)), 1.5))
            out.append(StatusReport(t - 0.5, t, "lv", 1.0, 2.0, 10.0, 0.5, 1.5, (3.0, 4.0), None))
    return out


def _write(path: Path, records: list[Message]) -> Path:
    with BagWriter(path, {"case": "columnar"}) as writer:
        for record in records:
            writer.write(record)
    return path


def _one_by_one(monkeypatch: pytest.MonkeyPatch, read: Callable[[], MissionLog]) -> MissionLog:
    with monkeypatch.context() as m:
        m.setattr(bag_reader, "_columnar", lambda *args: None)
        return read()


def _same(fast: MissionLog, slow: MissionLog) -> None:
    assert fast.report == slow.report
    assert fast.report.lines() == slow.report.lines()
    assert len(fast.records) == len(slow.records)
    for a, b in zip(fast.records, slow.records, strict=True):
        assert type(a) is type(b)
        assert a == b  # floats compared exactly


@pytest.mark.parametrize("t0", [0.0, T_EPOCH], ids=["sim", "epoch"])
@pytest.mark.parametrize("fmt", FORMATS)
def test_a_coopnav_bag_reads_the_same_as_one_message_at_a_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str, t0: float
) -> None:
    path = _write(tmp_path / f"log.{fmt}", _records(t0, np.random.default_rng(7)))
    fast = read_bag(path)
    _same(fast, _one_by_one(monkeypatch, lambda: read_bag(path)))
    assert len(fast.of_type(NavSample)) == 2 * N
    rows = read_bag_rows(path)
    assert rows.counts() == {"GroundTruth": 2 * N, "NavSample": 2 * N, "RangeMeasurement": N // 10,
                             "StatusReport": N // 10}  # fmt: skip


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_foreign_bag_with_bad_ranges_and_late_stamps_reads_the_same(
    foreign_bag: Callable[[str], object], foreign_map: Path, monkeypatch: pytest.MonkeyPatch, fmt: str
) -> None:
    bag = foreign_bag(fmt)
    tmap = load_topic_map(foreign_map)
    path = bag.path  # type: ignore[attr-defined]
    fast = read_bag(path, tmap)
    _same(fast, _one_by_one(monkeypatch, lambda: read_bag(path, tmap)))
    assert fast.report.n_rejected > 0  # the ranges topic went message by message, with its rejections
    assert fast.report.n_out_of_order == 1


@pytest.mark.parametrize("fmt", FORMATS)
def test_copies_of_a_stamp_are_screened_the_same(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str) -> None:
    records = _records(0.0, np.random.default_rng(3))
    navs = [r for r in records if isinstance(r, NavSample)]
    copy, clash = navs[10], navs[20]
    moved = NavSample(clash.t, clash.vehicle, clash.north + 1.0, clash.east, clash.depth, clash.heading, clash.speed)
    path = _write(tmp_path / f"dup.{fmt}", [*records, copy, moved])
    fast = read_bag(path)
    _same(fast, _one_by_one(monkeypatch, lambda: read_bag(path)))
    assert fast.report.rejected_by_reason == {"conflicting_stamp": 2, "duplicate": 1}
    assert len(fast.of_type(NavSample)) == 2 * N + 2 - 3  # two copies in, one dropped, a clashing pair rejected


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_bag_with_a_non_finite_pose_reads_the_same(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str) -> None:
    path = tmp_path / f"nan.{fmt}"
    records = _records(0.0, np.random.default_rng(5))
    with BagWriter(path, {}) as writer:
        for r in records:
            writer.write(r)
        types = writer._types  # a NaN position, which no coopnav record can hold: written as a raw message
        msg = odometry(types, 10**9, records[0], "lv/base_link_frd")  # type: ignore[arg-type]
        msg.pose.pose.position.x = math.nan
        writer._put(writer._odometry_topic("lv", "dr"), msgdefs.ODOMETRY, 10**9, msg)
    fast = read_bag(path)
    _same(fast, _one_by_one(monkeypatch, lambda: read_bag(path)))
    assert fast.report.rejected_by_reason == {"invalid": 1}

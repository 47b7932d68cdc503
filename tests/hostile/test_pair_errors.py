"""Issue 13: a map with the modems misnamed, a log that does not say its leader, a pair without ranges.

Reproductions of what a user of a multi-robot log met: the map ``coopnav
inspect`` used to suggest named the modems ``modem_1``, ... and ``coopnav
smooth`` then said "cannot tell the leader" and "no usable range ... check the
vehicle names", while the fix was the map's ``modems`` table. Each error is now
one line naming what the log holds and the exact flags or table to give; the
log is never touched and no output appears.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from filetree import digest

from coopnav.cli.main import main
from coopnav.errors import CoopnavError
from coopnav.estimators.protocol import Pair
from coopnav.io.bags import BagWriter
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.pipeline.replay import replay_log

ROBOTS = ("robot1", "robot2", "robot3")
LINKS = (("robot1", "robot2"), ("robot2", "robot3"), ("robot1", "robot3"))
RANGES = "/coopnav/ranges"  # where BagWriter puts ranges of one sigma
SIGMA_M = 0.5


def fleet_records(links: tuple[tuple[str, str], ...] = LINKS) -> list[Message]:
    """Ten seconds of three robots' DR, with a range on each link (so modem ids 1, 2, 3 in name order)."""
    records: list[Message] = []
    for t in range(10):
        records += [NavSample(float(t), name, 10.0 * k, float(t), 2.0, 0.0, 1.0) for k, name in enumerate(ROBOTS)]
        src, dst = links[t % len(links)]
        records.append(RangeMeasurement(t + 0.5, src, dst, 10.0, SIGMA_M))
    return records


def write_bag(path: Path) -> Path:
    with BagWriter(path, {"generator": "test"}) as bag:
        for record in fleet_records():
            bag.write(record)
    return path


def map_with(modems: str) -> str:
    vehicles = "".join(f'[vehicles.{n}]\ndr = "/coopnav/{n}/dr"\n\n' for n in ROBOTS)
    return f'{vehicles}[[ranges]]\ntopic = "{RANGES}"\nsigma_m = {SIGMA_M}\nmodems = {modems}\n'


def smooth_error(capsys: pytest.CaptureFixture[str], log: Path, out: Path, *args: str) -> str:
    before = digest(log)
    assert main(["smooth", str(log), "--out", str(out), *args]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    # Before it, at most the read report's lines (what reading rejected), never a second error.
    assert [line for line in lines if ": error: " in line] == lines[-1:]
    assert not out.exists()
    assert digest(log) == before
    return lines[-1]


ALL_NAMED = 'modems = {1 = "robot1", 2 = "robot2", 3 = "robot3"}'


@pytest.mark.parametrize(
    ("modems", "found"),
    [
        # The table the old suggestion wrote: every id named modem_N.
        ('{1 = "modem_1", 2 = "modem_2", 3 = "modem_3"}',
         ', which the modems table of the topic map {map} names 1 = "modem_1", 2 = "modem_2", 3 = "modem_3", '
         "not after the vehicles with DR (robot1, robot2, robot3)"),
        # One id left out: its ranges were rejected as from an unknown modem.
        ('{1 = "robot1", 3 = "robot3"}',
         ', and the modems table of the topic map {map} leaves out ids 2 (it names 1 = "robot1", 3 = "robot3")'),
    ],
)  # fmt: skip
def test_a_misnamed_modems_table_is_named_with_the_table_to_give(
    modems: str, found: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path / "fleet.bag")
    topics = tmp_path / "map.toml"
    topics.write_text(map_with(modems), encoding="utf-8")
    line = smooth_error(capsys, bag, tmp_path / "out", "--topics", str(topics), "--lv", "robot1", "--fv", "robot2")
    assert line == (
        "coopnav smooth: error: no usable range between 'robot2' and 'robot1' in the log: "
        f"the ranges on {RANGES} are between modem ids 1, 2, 3{found.format(map=topics)}; "
        f"set {ALL_NAMED} in its [[ranges]] table for '{RANGES}'"
    )


def jsonl_log(path: Path, links: tuple[tuple[str, str], ...]) -> Path:
    with MissionLogWriter(path, {"generator": "test"}) as log:
        for record in fleet_records(links):
            log.write(record)
    return path


def test_a_log_without_status_reports_asks_for_the_pair_it_ranges(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = jsonl_log(tmp_path / "fleet.jsonl", (("robot2", "robot3"),))
    assert smooth_error(capsys, log, tmp_path / "out", "--fv", "robot2") == (
        "coopnav smooth: error: cannot tell the leader from the log: no status reports name it; vehicles with DR: "
        "robot1, robot2, robot3; ranges between robot2-robot3 (10); give --lv robot3"
    )


def test_without_flags_three_vehicles_are_a_fleet_and_the_unranged_one_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = jsonl_log(tmp_path / "fleet.jsonl", (("robot2", "robot3"),))
    assert main(["smooth", str(log), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["coopnav smooth: 'robot1' has DR but no range to another vehicle: no track of it"]
    summary = json.loads((tmp_path / "out" / "fleet.json").read_text())
    assert (summary["vehicles"], summary["unranged"]) == (["robot2", "robot3"], ["robot1"])


def test_a_pair_without_ranges_is_told_the_pairs_with_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = jsonl_log(tmp_path / "fleet.jsonl", (("robot2", "robot3"), ("robot1", "robot3"), ("robot2", "robot3")))
    assert smooth_error(capsys, log, tmp_path / "out", "--lv", "robot1", "--fv", "robot2") == (
        "coopnav smooth: error: no usable range between 'robot2' and 'robot1' in the log: its ranges are between "
        "robot2-robot3 (7), robot1-robot3 (3) (vehicles with DR: robot1, robot2, robot3); "
        "give a pair with ranges, e.g. --lv robot3 --fv robot2"
    )


def test_suggest_never_overwrites_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / "fleet.bag")
    edited = tmp_path / "map.toml"
    edited.write_text("# my edits\n", encoding="utf-8")
    before = digest(bag)
    assert main(["inspect", str(bag), "--suggest", str(edited)]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        f"coopnav inspect: error: --suggest {edited} exists; "
        "give a new file name, or remove it to write the guess again"
    ]
    assert edited.read_text(encoding="utf-8") == "# my edits\n"
    assert digest(bag) == before


def test_suggest_refuses_a_jsonl_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = jsonl_log(tmp_path / "fleet.jsonl", LINKS)
    assert main(["inspect", str(log), "--suggest", str(tmp_path / "map.toml")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"coopnav inspect: error: --suggest is for bags: {log} is a JSONL log, which names its record types itself"
    ]
    assert not (tmp_path / "map.toml").exists()


def test_ranges_after_the_followers_dr_are_named_so() -> None:
    # Ranges between the pair exist, but the FV's DR stops before them: not a naming fault.
    records = [r for r in fleet_records() if not (isinstance(r, NavSample) and r.vehicle == "robot2" and r.t > 3)]
    late = [r for r in records if not isinstance(r, RangeMeasurement) or r.t > 4]
    n = sum(isinstance(r, RangeMeasurement) and {r.src, r.dst} == {"robot1", "robot2"} for r in late)
    with pytest.raises(
        CoopnavError,
        match=rf"^no usable range between 'robot2' and 'robot1' in the log: {n} ranges between them from "
        r"t=6\.500 s, but the DR of 'robot2' ends at t=3\.000 s; a range is used once the FV's DR reaches its time",
    ):
        replay_log(late, "ekf", Pair(fv="robot2", lv="robot1"))

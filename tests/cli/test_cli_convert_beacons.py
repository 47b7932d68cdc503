"""``coopnav convert`` keeps a log's fixed beacons: bag and JSONL both carry them, through every round trip."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from coopnav.cli.main import main
from coopnav.errors import LogFormatError
from coopnav.io.bags import BagWriter
from coopnav.io.bags.beacons import DEFAULT_SURVEY_SIGMA_M, Beacon
from coopnav.io.formats.pyfg import read_pyfg
from coopnav.io.log import read_log
from coopnav.io.missionlog import read_mission_log
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import RangeMeasurement

SAMPLE = Path(__file__).parents[2] / "datasets" / "sample-ftl" / "mission.bag"
#: One surveyed with depth and its own sigma, one horizontal only at the default (exact) sigma.
BEACONS = (Beacon("bcn1", 120.5, -40.25, 30.0, 0.5), Beacon("bcn2", -7.125, 3.0e3))


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sample log with two beacons and a range to one, written by coopnav."""
    path = tmp_path_factory.mktemp("beacons") / "with_beacons.bag"
    records = read_log(SAMPLE).records
    with BagWriter(path, {"source": "test"}, BEACONS) as writer:
        for r in records:
            writer.write(r)
        writer.write(RangeMeasurement(max(r.t for r in records if isinstance(r, RangeMeasurement)) + 1.0, "fv",
                                      "bcn1", 42.0, 0.5))  # fmt: skip
    return path


def test_a_bag_carries_its_beacons(bag: Path) -> None:
    log = read_log(bag)
    assert log.beacons == BEACONS
    assert log.beacons[1].sigma_m == DEFAULT_SURVEY_SIGMA_M


@pytest.mark.parametrize("chain", [("jsonl", "bag"), ("mcap", "db3", "jsonl")])
def test_converting_keeps_the_beacons(bag: Path, tmp_path: Path, chain: tuple[str, ...]) -> None:
    source, before = bag, read_log(bag)
    for i, suffix in enumerate(chain):
        out = tmp_path / f"step{i}.{suffix}"
        assert main(["convert", str(source), str(out)]) == 0
        source = out
    after = read_log(source)
    assert after.beacons == BEACONS
    assert after.records == before.records


def test_the_jsonl_header_holds_them_as_a_topic_maps_tables(tmp_path: Path) -> None:
    path = tmp_path / "log.jsonl"
    with MissionLogWriter(path, {}, BEACONS) as writer:
        writer.write(RangeMeasurement(1.0, "fv", "bcn1", 42.0, 0.5))
    header = json.loads(path.read_text().splitlines()[0])
    assert header["beacons"] == {
        "bcn1": {"north": 120.5, "east": -40.25, "depth": 30.0, "sigma_m": 0.5},
        "bcn2": {"north": -7.125, "east": 3000.0, "sigma_m": DEFAULT_SURVEY_SIGMA_M},
    }
    assert read_mission_log(path).beacons == BEACONS
    # Without beacons the header is as before: no key.
    plain = tmp_path / "plain.jsonl"
    with MissionLogWriter(plain, {}) as writer:
        writer.write(RangeMeasurement(1.0, "fv", "bcn1", 42.0, 0.5))
    assert "beacons" not in json.loads(plain.read_text().splitlines()[0])
    assert read_mission_log(plain).beacons == ()


def test_a_bad_beacon_in_the_header_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.jsonl"
    header = {"format": "coopnav-missionlog", "version": 1, "metadata": {}, "beacons": {"bcn1": {"north": 1.0}}}
    path.write_text(json.dumps(header) + "\n" + '{"type": "RangeMeasurement", "t": 1.0, "src": "a", "dst": "bcn1", '
                    '"range_m": 4.0, "sigma_m": 0.5}\n')  # fmt: skip
    with pytest.raises(LogFormatError, match=r"bad\.jsonl:1: the header's beacons: beacons\.bcn1: give both 'north'"):
        read_mission_log(path)


SIGMAS = ("--odom-sigma", "0.05", "--heading-sigma", "0.001")


def test_a_pyfg_graph_takes_the_logs_beacons(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "g.pyfg"
    assert main(["convert", str(bag), str(out), *SIGMAS]) == 0
    landmarks = {lm.name: (lm.x, lm.y) for lm in read_pyfg(out).landmarks}
    assert landmarks == {"L0": (120.5, -40.25)}  # bcn1 as PyFG names it; bcn2 has no range, so no vertex
    # Its survey sigma is the landmark prior's: the PyFG file read back gives the same beacon.
    assert [(b.north, b.east, b.sigma_m) for b in read_log(out).beacons] == [(120.5, -40.25, 0.5)]


def test_a_beacon_flag_moves_a_logs_beacon_and_says_so(bag: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    out = tmp_path / "g.pyfg"
    assert main(["convert", str(bag), str(out), *SIGMAS, "--beacon", "bcn1=1,2"]) == 0
    assert "--beacon bcn1: replaces the log's position (120.5, -40.25) with (1.0, 2.0)" in capsys.readouterr().err
    assert [(lm.x, lm.y) for lm in read_pyfg(out).landmarks] == [(1.0, 2.0)]

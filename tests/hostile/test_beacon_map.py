"""Hostile topic maps' beacons and per-link sigmas (issues 13, 14): one line naming the key and the fix."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from filetree import digest

from coopnav.cli.main import main
from coopnav.errors import ConfigError
from coopnav.estimators.graph import GraphConfig
from coopnav.io.bags import topic_map_from_mapping

SAMPLE = Path(__file__).parents[2] / "datasets" / "sample-ftl" / "mission.bag"
HEAD = """
[vehicles.robot1]
dr = "/robot1/odom"

[[ranges]]
topic = "/acomms/range"
sigma_m = 0.5
modems = {1 = "robot1", 2 = "robot2", 9 = "bcn1"}
"""


def _refused(text: str) -> str:
    with pytest.raises(ConfigError) as info:
        topic_map_from_mapping(tomllib.loads(HEAD + text), "map.toml")
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('link_sigma_m = {"robot1~robot9" = 0.1}\n',
         "link_sigma_m: 'robot1~robot9' names 'robot9', which is no modem of this topic; use the modems' names: "
         "bcn1, robot1, robot2"),
        ('link_sigma_m = {"robot1-robot2" = 0.1}\n', "'robot1-robot2' names no link; join two modem names with"),
        ('link_sigma_m = {"robot1~robot1" = 0.1}\n', "'robot1~robot1' names no link"),
        ('link_sigma_m = {"a~b~c" = 0.1}\n', "'a~b~c' names no link"),
        ('link_sigma_m = {"robot1~robot2" = 0.0}\n', "robot1~robot2=0.0 m must be > 0"),
        ('link_sigma_m = {"robot1~robot2" = -0.1}\n', "robot1~robot2=-0.1 m must be > 0"),
        ('link_sigma_m = {"robot1~robot2" = nan}\n', "robot1~robot2=nan m is not a finite number"),
        ('link_sigma_m = {"robot1~robot2" = inf}\n', "robot1~robot2=inf m is not a finite number"),
        ('link_sigma_m = {"robot1~robot2" = "0.1"}\n', "link_sigma_m.robot1~robot2='0.1' must be a number > 0 (m)"),
        ('link_sigma_m = {"robot1~robot2" = true}\n', "link_sigma_m.robot1~robot2=True must be a number > 0 (m)"),
        ('link_sigma_m = {"robot1~robot2" = 0.1, "robot2~robot1" = 0.2}\n',
         "the link 'robot1~robot2' is given twice (in both orders); give it once"),
        ("link_sigma_m = 0.1\n", 'link_sigma_m must be a table of links to sigmas, e.g. link_sigma_m = {"a~b" = 0.03}'),
        ("\n[beacons.bcn1]\nnorth = 1.0\n", "beacons.bcn1: give both 'north' and 'east' (m)"),
        ('\n[beacons.bcn1]\nframe = "enu"\nnorth = 1.0\neast = 2.0\n',
         "beacons.bcn1: unknown key 'east'; a frame = 'enu' beacon has frame, sigma_m, x, y, z"),
        ('\n[beacons.bcn1]\nframe = "utm"\nnorth = 1.0\neast = 2.0\n',
         "beacons.bcn1.frame='utm': choose 'ned' (north, east, depth) or 'enu' (x, y, z)"),
        ("\n[beacons.bcn1]\nnorth = nan\neast = 2.0\n", "beacons.bcn1.north=nan m is not a finite number"),
        ("\n[beacons.bcn1]\nnorth = 1e30\neast = 2.0\n", "beacons.bcn1.north=1e+30 m"),
        ("\n[beacons.bcn1]\nnorth = 1.0\neast = 2.0\ndepth = 1e5\n", "beacons.bcn1.depth=100000.0 m"),
        ('\n[beacons.bcn1]\nnorth = "1"\neast = 2.0\n', "beacons.bcn1.north='1' must be a number (m)"),
        ("\n[beacons.bcn1]\nnorth = 1.0\neast = 2.0\nsigma_m = 0.0\n", "beacons.bcn1.sigma_m=0.0 m must be > 0"),
        ("\n[beacons.robot1]\nnorth = 1.0\neast = 2.0\n",
         "'robot1' is both a vehicle and a beacon; a beacon has no DR: rename one"),
        ("\n[beacons]\nbcn1 = 3.0\n", "beacons.bcn1 must be a table: [beacons.bcn1] north = 120.5 east = -40.0"),
        ("max_rnage_m = 3\n",
         "ranges[0]: unknown key 'max_rnage_m'; allowed keys: link_bias, link_scale, link_sigma_m, max_range_m, "
         "modems, sigma_m, topic"),
    ],
)  # fmt: skip
def test_a_bad_beacon_or_link_names_the_key_and_the_fix(text: str, expected: str) -> None:
    assert expected in _refused(text)


def test_beacons_that_are_no_table_are_refused() -> None:
    with pytest.raises(ConfigError, match=r"^map.toml: beacons must be a table of tables: \[beacons.bcn1\] north"):
        topic_map_from_mapping({"beacons": 3}, "map.toml")


def test_a_beacon_sigma_for_no_beacon_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"^beacon_sigma_by_name\['bcn9'\]: no such beacon; give its position in"):
        GraphConfig(beacons={"bcn1": (0.0, 0.0)}, beacon_sigma_by_name={"bcn9": 0.1})
    with pytest.raises(ConfigError, match=r"^beacon_sigma_by_name\['bcn1'\]=0.0 m must be > 0"):
        GraphConfig(beacons={"bcn1": (0.0, 0.0)}, beacon_sigma_by_name={"bcn1": 0.0})
    assert GraphConfig(beacons={"bcn1": (0.0, 0.0)}, beacon_sigma_by_name={"bcn1": 0.5}).beacon_sigma("bcn1") == 0.5


def test_the_cli_refuses_a_bad_link_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    map_path = tmp_path / "map.toml"
    map_path.write_text(HEAD + 'link_sigma_m = {"robot1~bcn2" = 0.1}\n', encoding="utf-8")
    before = digest(map_path), digest(SAMPLE)
    out = tmp_path / "out"
    assert main(["smooth", str(SAMPLE), "--topics", str(map_path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("\n") == 1
    assert "link_sigma_m: 'bcn2~robot1' names 'bcn2', which is no modem of this topic; use the modems' names" in err
    assert not out.exists()
    assert (digest(map_path), digest(SAMPLE)) == before

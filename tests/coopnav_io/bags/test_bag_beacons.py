"""The topic map's fixed beacons and per-link range sigmas (issue 13): keys, frames and the round trip."""

from __future__ import annotations

import tomllib

from coopnav.io.bags import TopicMap, topic_map_from_mapping
from coopnav.io.bags.beacons import DEFAULT_SURVEY_SIGMA_M, Beacon

MAP = """
[vehicles.robot1]
dr = "/robot1/odom"

[vehicles.robot2]
dr = "/robot2/odom"

[[ranges]]
topic = "/acomms/range"
sigma_m = 0.5
modems = {1 = "robot1", 2 = "robot2", 9 = "bcn1", 10 = "bcn2", 11 = "bcn3"}
link_sigma_m = {"robot2~robot1" = 0.03, "bcn1~robot1" = 0.15}

[beacons.bcn1]
north = 120.5
east = -40.0
depth = 30.0
sigma_m = 0.5

[beacons.bcn2]
frame = "enu"
x = 1.5
y = -2.25
z = -3.0

[beacons.bcn3]
north = 7.0
east = 8.0
"""


def _map(text: str) -> TopicMap:
    return topic_map_from_mapping(tomllib.loads(text), "map.toml")


def test_beacons_are_read_in_ned_whatever_frame_the_survey_used() -> None:
    tmap = _map(MAP)
    assert tmap.beacons == (
        Beacon("bcn1", 120.5, -40.0, 30.0, 0.5),
        # ENU: x is east, y north, z up; each is one copy or one negation, so exact.
        Beacon("bcn2", -2.25, 1.5, 3.0, DEFAULT_SURVEY_SIGMA_M),
        Beacon("bcn3", 7.0, 8.0, None, DEFAULT_SURVEY_SIGMA_M),
    )
    assert tmap.beacons[0].position == (120.5, -40.0, 30.0)
    assert tmap.beacons[2].position == (7.0, 8.0)


def test_a_link_sigma_overrides_the_topics_in_either_order() -> None:
    (entry,) = _map(MAP).ranges
    assert entry.link_sigma_m == (("bcn1~robot1", 0.15), ("robot1~robot2", 0.03))
    assert entry.sigma_between("robot1", "robot2") == 0.03
    assert entry.sigma_between("robot2", "robot1") == 0.03
    assert entry.sigma_between("bcn1", "robot1") == 0.15
    assert entry.sigma_between("robot2", "bcn1") == 0.5  # no link of its own: the topic's


def test_to_toml_round_trips_beacons_and_links() -> None:
    tmap = _map(MAP)
    text = tmap.to_toml()
    assert _map(text) == tmap
    assert 'link_sigma_m = {"bcn1~robot1" = 0.15, "robot1~robot2" = 0.03}' in text
    # Written back in NED, the default sigma left out.
    assert '[beacons."bcn2"]\nnorth = -2.25\neast = 1.5\ndepth = 3.0\n' in text
    assert '[beacons."bcn3"]\nnorth = 7.0\neast = 8.0\n' in text


def test_a_map_without_beacons_or_links_writes_neither() -> None:
    head, _, _ = MAP.partition("[beacons.bcn1]")
    tmap = _map(head.replace('link_sigma_m = {"robot2~robot1" = 0.03, "bcn1~robot1" = 0.15}', ""))
    text = tmap.to_toml()
    assert "beacons" not in text
    assert "link_sigma_m" not in text
    assert _map(text) == tmap

"""The topic map's per-link range unknowns (issue 13): ``link_bias`` / ``link_scale`` into the fleet graph's config."""

from __future__ import annotations

import tomllib

import pytest

from coopnav.errors import ConfigError
from coopnav.io.bags import TopicMap, topic_map_from_mapping
from coopnav.pipeline.fleet import fleet_config

MAP = """
[vehicles.robot1]
dr = "/robot1/odom"

[vehicles.robot2]
dr = "/robot2/odom"

[[ranges]]
topic = "/acomms/range"
sigma_m = 0.5
modems = {1 = "robot1", 2 = "robot2", 9 = "bcn1"}
link_bias = ["robot1~bcn1"]
link_scale = true

[[ranges]]
topic = "/usbl/range"
sigma_m = 0.2
modems = {3 = "robot2", 4 = "bcn2"}
link_bias = true

[beacons.bcn1]
north = 1.0
east = 2.0

[beacons.bcn2]
north = 3.0
east = 4.0
"""


def _map(text: str) -> TopicMap:
    return topic_map_from_mapping(tomllib.loads(text), "map.toml")


def test_links_are_named_or_every_link_of_the_table() -> None:
    tmap = _map(MAP)
    assert tmap.ranges[0].link_bias == ("bcn1~robot1",)
    assert tmap.ranges[0].link_scale == ("bcn1~robot1", "bcn1~robot2", "robot1~robot2")
    assert tmap.ranges[1].link_bias == ("bcn2~robot2",)
    assert tmap.ranges[1].link_scale == ()
    assert tmap.link_unknowns() == (("bcn1~robot1", "bcn2~robot2"), ("bcn1~robot1", "bcn1~robot2", "robot1~robot2"))


def test_they_flow_into_the_fleet_graphs_ranges() -> None:
    ranges = fleet_config(link_unknowns=_map(MAP).link_unknowns()).ranges
    assert ranges.biased("bcn2~robot2")
    assert not ranges.biased("bcn1~robot2")
    assert ranges.scale_of("robot1~robot2") == "link"
    assert ranges.scale_of("bcn2~robot2") is None
    assert not ranges.bias
    assert ranges.scale == "off"


def test_to_toml_round_trips_them() -> None:
    tmap = _map(MAP)
    text = tmap.to_toml()
    assert 'link_bias = ["bcn1~robot1"]' in text
    assert _map(text) == tmap


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("3", r"ranges\[0\].link_bias=3: give true \(every link\) or links"),
        ('["robot1"]', r"ranges\[0\].link_bias: 'robot1' names no link"),
        ('["robot1~bcn7"]', r"link_bias: 'bcn7~robot1' names 'bcn7', which is no modem of this topic"),
    ],
)
def test_bad_links_are_named(value: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        _map(MAP.replace('link_bias = ["robot1~bcn1"]', f"link_bias = {value}"))

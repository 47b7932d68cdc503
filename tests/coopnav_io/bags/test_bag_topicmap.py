"""coopnav.io.bags.topicmap: the topic map file, checked, with one-line errors naming the key."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from coopnav.errors import ConfigError
from coopnav.io.bags import RangeTopic, TopicMap, VehicleTopics, load_topic_map, topic_map_from_mapping
from coopnav.io.screen import DEFAULT_MAX_RANGE_M


def parse(text: str) -> TopicMap:
    return topic_map_from_mapping(tomllib.loads(text), "map.toml")


def refused(text: str) -> str:
    with pytest.raises(ConfigError) as info:
        parse(text)
    message = str(info.value)
    assert "\n" not in message
    return message


RANGES = '[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {1 = "lv", 2 = "fv"}\n'
R = '[[ranges]]\ntopic = "/r"\n'


def test_a_map_file_loads_into_the_dataclasses(foreign_map: Path) -> None:
    tmap = load_topic_map(foreign_map)
    assert tmap.vehicles == (
        VehicleTopics("lv", "/auv1/odom", "/auv1/ground_truth/odom", "auto"),
        VehicleTopics("fv", "/auv2/nav/odom", None, "auto"),
    )
    assert tmap.ranges == (RangeTopic("/auv2/acomms/range", 2.5, ((3, "fv"), (7, "lv")), 5000.0),)
    assert tmap.range_topic("/auv2/acomms/range").names == {3: "fv", 7: "lv"}
    assert [(t, r.kind, r.vehicle, r.key) for t, r in tmap.roles().items()] == [
        ("/auv1/odom", "dr", "lv", "vehicles.lv.dr"),
        ("/auv1/ground_truth/odom", "truth", "lv", "vehicles.lv.truth"),
        ("/auv2/nav/odom", "dr", "fv", "vehicles.fv.dr"),
        ("/auv2/acomms/range", "ranges", None, "ranges[0]"),
    ]


def test_strings_or_lists_name_the_other_topics_and_defaults_apply() -> None:
    tmap = parse('status = "/s"\ncomms = ["/c1", "/c2"]\n' + RANGES)
    assert tmap.status == ("/s",)
    assert tmap.comms == ("/c1", "/c2")
    assert tmap.ranges[0].max_range_m == DEFAULT_MAX_RANGE_M
    assert parse('[ranges]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {1 = "a", 2 = "b"}\n').ranges[0].topic == "/r"


def test_to_toml_reads_back_to_an_equal_map(foreign_map: Path) -> None:
    tmap = load_topic_map(foreign_map)
    assert parse(tmap.to_toml()) == tmap
    odd = TopicMap(
        vehicles=(VehicleTopics('a "quoted" ünï\x7f', dr="/a", frame="enu"),),
        ranges=(RangeTopic("/r", 0.1, ((-5, "x"), (32767, "y")), 123.5),),
        status=("/s",), requests=("/q",), comms=("/c",), waypoints=("/w",), estimates=("/e",),
    )  # fmt: skip
    assert parse(odd.to_toml()) == odd


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("rnages = 1\n", "map.toml: unknown key 'rnages'; allowed keys: beacons, comms, estimates, ranges, requests"),
        ('[vehicles.lv]\ndr = "/a"\nodom = "/b"\n', "map.toml: vehicles.lv: unknown key 'odom'; allowed keys: dr,"),
        ('[vehicles.lv]\ndr = "lv/odom"\n', "vehicles.lv: dr='lv/odom' is not a topic name; bags store absolute"),
        ("[vehicles.lv]\n", "vehicles.lv: neither 'dr' nor 'truth' is given; give the vehicle at least one topic"),
        ('[vehicles.lv]\ndr = "/a"\nframe = "nde"\n', "vehicles.lv.frame='nde': choose one of 'auto', 'ned', 'enu'"),
        ("[vehicles.lv]\ndr = 5\n", "vehicles.lv.dr=5 must be a str"),
        ('vehicles = "lv"\n', "vehicles must be a table of tables"),
        ('[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\n', "ranges[0]: missing key 'modems'; name each modem id"),
        ('[[ranges]]\ntopic = "/r"\nmodems = {1 = "a"}\n', "ranges[0]: missing key 'sigma_m'"),
        (
            '[[ranges]]\ntopic = "/r"\nsigma_m = 0.0\nmodems = {1 = "a"}\n',
            "ranges[0]: sigma_m=0.0 must be a number > 0",
        ),
        (
            '[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmax_range_m = -5.0\nmodems = {1 = "a"}\n',
            "ranges[0]: max_range_m=-5.0 must be a number > 0",
        ),
        (
            '[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {lv = "a"}\n',
            "ranges[0].modems: key 'lv' is not a modem id",
        ),
        ('[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {40000 = "a"}\n', "id 40000 is outside int16"),
        ('[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {1 = 2}\n', "ranges[0].modems.1=2 must be a vehicle"),
        ('[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {1 = "a", 01 = "b"}\n', "an id appears twice"),
        ('[[ranges]]\ntopic = "/r"\nsigma_m = 1.0\nmodems = {}\n', "ranges[0]: no modems"),
        ("ranges = 3\n", "ranges must be tables"),
        (
            'status = "/s"\n[vehicles.lv]\ndr = "/s"\n',
            "'/s' is mapped twice (vehicles.lv.dr and status[0]); give it one",
        ),
        ('comms = ["c"]\n', "comms[0]='c' is not a topic name; bags store absolute names ('/c')"),
    ],
)
def test_a_bad_map_names_the_key_and_the_fix(text: str, expected: str) -> None:
    assert expected in refused(text)


def test_a_map_file_that_is_not_toml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "m.toml"
    path.write_text("[vehicles.lv\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=re.escape(f"topic map {path} is not valid TOML")):
        load_topic_map(path)
    with pytest.raises(ConfigError, match="cannot read topic map"):
        load_topic_map(tmp_path / "absent.toml")


def test_a_vehicle_named_twice_is_refused() -> None:
    with pytest.raises(ConfigError, match="a vehicle is named twice"):
        TopicMap(vehicles=(VehicleTopics("lv", dr="/a"), VehicleTopics("lv", dr="/b")))

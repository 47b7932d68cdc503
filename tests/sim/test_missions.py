"""Missions: waypoint validation, TOML loading, the raster generator."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coopnav.errors import ConfigError
from sim.missions import (
    MISSIONS_DIR,
    Mission,
    Waypoint,
    load_mission,
    mission_from_mapping,
    mission_to_toml,
    raster,
    thesis_raster,
)

GOOD_WAYPOINT = "north = 0.0\neast = 0.0\ndepth = 5.0\nspeed = 1.5\n"
ALLOWED_WAYPOINT = r"allowed keys: north, east, depth, speed"


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "m.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _one_waypoint_file(tmp_path: Path, waypoint_body: str, top: str = 'name = "m"\n') -> Path:
    return _write(tmp_path, f"{top}\n[[waypoint]]\n{GOOD_WAYPOINT}\n[[waypoint]]\n{waypoint_body}")


def test_round_trip_through_toml_text(tmp_path: Path) -> None:
    mission = Mission(
        name='odd "name" \\ with\ttab',
        waypoints=(Waypoint(0.0, 0.0, 0.0, 1.5), Waypoint(-12.25, 1e-5, 7.5, 0.3), Waypoint(1e6, -3.0, 100.0, 2.0)),
    )
    loaded = load_mission(_write(tmp_path, mission_to_toml(mission)))
    assert loaded == mission
    assert loaded.as_array().tolist() == [[0.0, 0.0], [-12.25, 1e-5], [1e6, -3.0]]


finite = st.floats(min_value=-1e7, max_value=1e7, allow_nan=False)


@settings(deadline=None, derandomize=True, database=None)  # the same examples on every machine
@given(
    name=st.text(min_size=1).filter(str.strip),
    points=st.lists(
        st.tuples(finite, finite, st.floats(0.0, 1e4), st.floats(1e-3, 10.0)),
        min_size=1,
        max_size=5,
    ),
)
def test_round_trip_any_mission(name: str, points: list[tuple[float, float, float, float]]) -> None:
    mission = Mission(name=name, waypoints=tuple(Waypoint(*p) for p in points))
    assert mission_from_mapping(tomllib.loads(mission_to_toml(mission)), "text") == mission


def test_mission_helpers() -> None:
    mission = Mission(
        "tri", (Waypoint(0.0, 0.0, 1.0, 1.0), Waypoint(3.0, 4.0, 1.0, 1.0), Waypoint(3.0, 10.0, 9.0, 1.0))
    )
    assert mission.legs() == 2
    # 5 m then 6 m: depth changes do not count.
    assert mission.length_m() == pytest.approx(11.0)
    assert mission.as_array().shape == (3, 2)
    single = Mission("here", (Waypoint(1.0, 2.0, 0.0, 1.0),))
    assert single.legs() == 0
    assert single.length_m() == 0.0
    assert single.as_array().tolist() == [[1.0, 2.0]]


def test_list_of_waypoints_is_stored_as_tuple() -> None:
    wps = [Waypoint(0.0, 0.0, 1.0, 1.0)]
    mission = Mission("m", wps)  # type: ignore[arg-type]
    assert mission.waypoints == (wps[0],)
    assert hash(mission) == hash(Mission("m", (wps[0],)))


def test_raster_heading_north_starboard() -> None:
    m = raster(line_length_m=200.0, line_spacing_m=20.0, n_lines=3, depth_m=5.0, speed_mps=1.5)
    np.testing.assert_allclose(m.as_array(), [[0, 0], [200, 0], [200, 20], [0, 20], [0, 40], [200, 40]], atol=1e-9)
    assert m.legs() == 5
    assert m.length_m() == pytest.approx(3 * 200.0 + 2 * 20.0)
    assert {wp.depth for wp in m.waypoints} == {5.0}
    assert {wp.speed for wp in m.waypoints} == {1.5}


def test_raster_heading_east_from_an_origin() -> None:
    m = raster(
        origin=(10.0, -5.0),
        heading_deg=90.0,
        line_length_m=100.0,
        line_spacing_m=30.0,
        n_lines=3,
        depth_m=0.0,
        speed_mps=1.0,
    )
    # Heading east, starboard is south.
    relative = np.array([[0, 0], [0, 100], [-30, 100], [-30, 0], [-60, 0], [-60, 100]])
    expected = relative + np.array([10.0, -5.0])
    np.testing.assert_allclose(m.as_array(), expected, atol=1e-9)
    assert m.length_m() == pytest.approx(3 * 100.0 + 2 * 30.0)


def test_raster_port_turns_the_other_way() -> None:
    m = raster(line_length_m=50.0, line_spacing_m=10.0, n_lines=2, depth_m=1.0, speed_mps=1.0, first_turn="port")
    np.testing.assert_allclose(m.as_array(), [[0, 0], [50, 0], [50, -10], [0, -10]], atol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 5, 10])
def test_raster_counts_and_length(n: int) -> None:
    m = raster(heading_deg=37.0, line_length_m=80.0, line_spacing_m=15.0, n_lines=n, depth_m=2.0, speed_mps=1.0)
    assert len(m.waypoints) == 2 * n
    assert m.legs() == 2 * n - 1
    assert m.length_m() == pytest.approx(n * 80.0 + (n - 1) * 15.0)


def test_thesis_raster() -> None:
    m = thesis_raster()
    assert m.legs() == 21
    assert len(m.waypoints) == 22
    legs = np.linalg.norm(np.diff(m.as_array(), axis=0), axis=1)
    np.testing.assert_allclose(legs[0::2], 200.0)
    np.testing.assert_allclose(legs[1::2], 20.0)
    assert m.length_m() == pytest.approx(11 * 200.0 + 10 * 20.0)
    assert {(wp.depth, wp.speed) for wp in m.waypoints} == {(5.0, 1.5)}
    # Heading north, first turn starboard: the lines step east; the 11th (odd count) runs north again.
    assert m.as_array()[-1].tolist() == pytest.approx([200.0, 200.0])


def test_box_sample_loads() -> None:
    m = load_mission(MISSIONS_DIR / "box.toml")
    assert m.name == "box"
    assert m.as_array().tolist() == [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]]
    assert m.legs() == 3
    assert m.length_m() == pytest.approx(300.0)


def test_integer_values_load_as_numbers(tmp_path: Path) -> None:
    m = load_mission(_write(tmp_path, 'name = "m"\n[[waypoint]]\nnorth = 1\neast = -2\ndepth = 0\nspeed = 2\n'))
    assert m.waypoints == (Waypoint(1.0, -2.0, 0.0, 2.0),)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (GOOD_WAYPOINT + "sped = 1.0\n", rf"waypoint\[1\]: unknown key 'sped'; {ALLOWED_WAYPOINT}"),
        ("north = 0.0\neast = 0.0\ndepth = 5.0\n", r"waypoint\[1\]: missing key 'speed'; add speed = <m/s>"),
        ("north = 0.0\neast = 0.0\nspeed = 1.0\n", r"waypoint\[1\]: missing key 'depth'; add depth = <m>"),
        (
            'north = "10"\neast = 0.0\ndepth = 5.0\nspeed = 1.0\n',
            r"waypoint\[1\]\.north='10' is a str; give a number in m, e.g\. north = 1\.0",
        ),
        (
            "north = 0.0\neast = true\ndepth = 5.0\nspeed = 1.0\n",
            r"waypoint\[1\]\.east=True is a bool; give a number in m",
        ),
        (
            "north = 0.0\neast = 0.0\ndepth = nan\nspeed = 1.0\n",
            r"waypoint\[1\]\.depth=nan m is not a finite number; give a finite number in m",
        ),
        (
            "north = inf\neast = 0.0\ndepth = 1.0\nspeed = 1.0\n",
            r"waypoint\[1\]\.north=inf m is not a finite number",
        ),
        (
            "north = 0.0\neast = 0.0\ndepth = -1.0\nspeed = 1.0\n",
            r"waypoint\[1\]\.depth=-1\.0 m must be >= 0; depth is positive down",
        ),
        (
            "north = 0.0\neast = 0.0\ndepth = 1.0\nspeed = 0.0\n",
            r"waypoint\[1\]\.speed=0\.0 m/s must be > 0; give the speed",
        ),
        (
            "north = 0.0\neast = 0.0\ndepth = 1.0\nspeed = -2\n",
            r"waypoint\[1\]\.speed=-2 m/s must be > 0",
        ),
        (
            "north = 0.0\neast = 0.0\ndepth = 1.0\nspeed = [1.0]\n",
            r"waypoint\[1\]\.speed=\[1\.0\] is a list; give a number in m/s",
        ),
    ],
)
def test_bad_waypoint_names_key_and_place(tmp_path: Path, body: str, match: str) -> None:
    path = _one_waypoint_file(tmp_path, body)
    with pytest.raises(ConfigError, match=match) as info:
        load_mission(path)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            f'name = "m"\nnme = "x"\n[[waypoint]]\n{GOOD_WAYPOINT}',
            r"top level: unknown key 'nme'; allowed keys: name, waypoint",
        ),
        (f"[[waypoint]]\n{GOOD_WAYPOINT}", r"missing key 'name'; add name = "),
        ('name = "m"\n', r"missing key 'waypoint'; add at least one \[\[waypoint\]\] table"),
        ('name = "m"\nwaypoint = []\n', r"waypoint=\[\] must be one or more \[\[waypoint\]\] tables"),
        ('name = "m"\nwaypoint = 3\n', r"waypoint=3 must be one or more \[\[waypoint\]\] tables"),
        ('name = "m"\nwaypoint = [1.0]\n', r"waypoint\[0\] is a float; write it as a \[\[waypoint\]\] table"),
        (f"name = 7\n[[waypoint]]\n{GOOD_WAYPOINT}", r"name=7 must be a non-empty string"),
        (f'name = "  "\n[[waypoint]]\n{GOOD_WAYPOINT}', r"name='  ' must be a non-empty string"),
    ],
)
def test_bad_top_level(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_mission(_write(tmp_path, text))


def test_mission_from_mapping_names_where() -> None:
    data = {"name": "m", "waypoint": [{"north": 0.0, "east": 0.0, "depth": 1.0, "speed": 1.0, "x": 1}]}
    with pytest.raises(ConfigError, match=rf"^cfg\[mission\]: waypoint\[0\]: unknown key 'x'; {ALLOWED_WAYPOINT}$"):
        mission_from_mapping(data, "cfg[mission]")


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    with pytest.raises(ConfigError, match=r"cannot read mission file .*nope\.toml: No such file or directory"):
        load_mission(path)


def test_bad_toml_names_the_file_and_the_parser_message(tmp_path: Path) -> None:
    path = _write(tmp_path, 'name = "m"\n[[waypoint]]\nnorth 0.0\n')
    with pytest.raises(ConfigError, match=r"mission file .*m\.toml is not valid TOML: .*line 3") as info:
        load_mission(path)
    assert "\n" not in str(info.value)


def test_non_utf8_file(tmp_path: Path) -> None:
    path = tmp_path / "latin.toml"
    path.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(ConfigError, match=r"latin\.toml is not UTF-8 text"):
        load_mission(path)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"line_length_m": 0.0}, r"line_length_m=0\.0 m must be > 0"),
        ({"line_spacing_m": -1.0}, r"line_spacing_m=-1\.0 m must be > 0"),
        ({"line_spacing_m": float("nan")}, r"line_spacing_m=nan m is not a finite number"),
        ({"n_lines": 0}, r"n_lines=0 must be an integer >= 1"),
        ({"n_lines": 2.0}, r"n_lines=2\.0 must be an integer >= 1"),
        ({"depth_m": -0.5}, r"depth=-0\.5 m must be >= 0"),
        ({"speed_mps": 0.0}, r"speed=0\.0 m/s must be > 0"),
        ({"heading_deg": 400.0}, r"heading_deg=400\.0 deg is outside \[-360, 360\]"),
        ({"heading_deg": "north"}, r"heading_deg='north' is a str; give a number in deg"),
        ({"origin": (1.0,)}, r"origin=\(1\.0,\) must be \(north, east\)"),
        ({"origin": (0.0, float("inf"))}, r"origin\[1\]=inf m is not a finite number"),
        ({"first_turn": "left"}, r"first_turn='left': use 'starboard' or 'port'"),
        ({"name": ""}, r"name='' must be a non-empty string"),
    ],
)
def test_bad_raster_arguments(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {
        "line_length_m": 100.0,
        "line_spacing_m": 10.0,
        "n_lines": 2,
        "depth_m": 1.0,
        "speed_mps": 1.0,
    }
    args.update(kwargs)
    with pytest.raises(ConfigError, match=match):
        raster(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("waypoints", "match"),
    [
        ((), r"waypoints=\(\) must hold at least one waypoint"),
        (((0.0, 0.0, 1.0, 1.0),), r"waypoints\[0\]=\(0\.0, 0\.0, 1\.0, 1\.0\) is a tuple; give a Waypoint"),
        (None, r"waypoints=None must be a tuple of Waypoint"),
    ],
)
def test_bad_mission_fields(waypoints: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        Mission("m", waypoints)  # type: ignore[arg-type]


def test_waypoint_is_frozen_and_validated() -> None:
    wp = Waypoint(1.0, 2.0, 3.0, 4.0)
    with pytest.raises(AttributeError):
        wp.north = 5.0  # type: ignore[misc]
    with pytest.raises(ConfigError, match=r"speed=-1\.0 m/s must be > 0"):
        Waypoint(0.0, 0.0, 0.0, -1.0)

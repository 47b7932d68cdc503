"""``coopnav inspect --suggest`` on a foreign multi-robot bag: the map it writes smooths the bag unchanged (issue 13).

The bag is what a lab's recording gives: three robots, each with its own DR
(``/robotN/odom``, ENU ``nav_msgs/Odometry``) and motion-capture truth
(``/robotN/vicon/odom``), and one range topic whose modem ids are the robots'
numbers (``robot1`` carries modem 1). It is written with rosbags directly
(the conftest's writer), never by coopnav.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import NS, T0, _Bag, quaternion_from_rpy
from filetree import digest

from coopnav.cli.main import main
from coopnav.io.bags import load_topic_map, msgdefs, read_bag
from coopnav.io.bags.modems import match_modems
from coopnav.io.bags.suggest import suggest_topic_map
from coopnav.messages import GroundTruth, RangeMeasurement

ROBOTS = ("robot1", "robot2", "robot3")
RANGE_TOPIC = "/robot2/acomms/range"
DURATION_S = 120
RANGE_EVERY_S = 2
RANGE_SIGMA_M = 0.3
# Each robot circles its own centre (east, north, m) at its own rate (rad/s); DR drifts at its own velocity (m/s).
CENTRES = ((0.0, 0.0), (60.0, 10.0), (20.0, 70.0))
RADIUS_M = 15.0
RATES = (0.02, -0.025, 0.03)
DRIFTS = ((0.04, -0.02), (-0.03, 0.05), (0.02, 0.03))
PAIRS = ((1, 2), (2, 3), (1, 3))


def truth_at(k: int, t: float) -> tuple[float, float, float]:
    """Robot ``k``'s true (east, north) and ENU yaw at ``t`` s."""
    (ce, cn), w = CENTRES[k], RATES[k]
    east, north = ce + RADIUS_M * math.cos(w * t), cn + RADIUS_M * math.sin(w * t)
    yaw = w * t + math.copysign(math.pi / 2, w)  # the circle's tangent, in the sense of travel
    return east, north, yaw


def write_fleet_bag(path: Path, fmt: str, seed: int = 5) -> Path:
    """Write the three-robot bag (``fmt``: ``"bag"`` or ``"mcap"``)."""
    rng = np.random.default_rng(seed)
    bag = _Bag(path, fmt)
    for s in range(DURATION_S + 1):
        ns = (T0 + s) * NS
        for k, name in enumerate(ROBOTS):
            east, north, yaw = truth_at(k, s)
            q = quaternion_from_rpy(0.0, 0.0, yaw)
            speed = RADIUS_M * abs(RATES[k])
            de, dn = DRIFTS[k]
            bag.odometry(f"/{name}/odom", ns, ns, "odom", (east + de * s, north + dn * s, -2.0), q, (speed, 0.0))
            bag.odometry(f"/{name}/vicon/odom", ns, ns, "world", (east, north, -2.0), q, (speed, 0.0))
        if s % RANGE_EVERY_S == 0 and s > 0:
            a, b = PAIRS[(s // RANGE_EVERY_S) % len(PAIRS)]
            (ae, an, _), (be, bn, _) = truth_at(a - 1, s), truth_at(b - 1, s)
            value = math.hypot(ae - be, an - bn) + float(rng.normal(0.0, RANGE_SIGMA_M))
            bag.acoustic_range(RANGE_TOPIC, ns, a, b, value)
    bag.close()
    return path


@pytest.fixture
def fleet_bag(tmp_path: Path) -> Callable[[str], Path]:
    """The three-robot bag in one format."""
    return lambda fmt: write_fleet_bag(tmp_path / ("fleet.bag" if fmt == "bag" else f"fleet_{fmt}"), fmt)


def suggest(bag: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> str:
    assert main(["inspect", str(bag), "--suggest", str(out)]) == 0
    assert f"wrote the guessed topic map to {out}" in capsys.readouterr().out
    return out.read_text(encoding="utf-8")


# Between the two formats every robot is in a smoothed pair (a pair run scores its two robots' truth).
@pytest.mark.parametrize(("fmt", "lv", "fv"), [("bag", "robot1", "robot2"), ("mcap", "robot3", "robot2")])
def test_the_suggested_map_smooths_the_bag_unchanged(
    fmt: str, lv: str, fv: str, fleet_bag: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = fleet_bag(fmt)
    before = digest(bag)
    map_path = tmp_path / "map.toml"
    text = suggest(bag, map_path, capsys)
    for name in ROBOTS:
        assert f'[vehicles."{name}"]\ndr = "/{name}/odom"\ntruth = "/{name}/vicon/odom"\n' in text
    assert 'modems = {1 = "robot1", 2 = "robot2", 3 = "robot3"}  # ids seen in the bag' in text
    assert "TODO" not in text
    log = read_bag(bag, load_topic_map(map_path))
    assert sorted({r.vehicle for r in log.of_type(GroundTruth)}) == list(ROBOTS)
    assert {(r.src, r.dst) for r in log.of_type(RangeMeasurement)} == {(f"robot{a}", f"robot{b}") for a, b in PAIRS}
    out = tmp_path / "smoothed"
    argv = ["smooth", str(bag), "--topics", str(map_path), "--lv", lv, "--fv", fv, "--out", str(out)]
    assert main(argv) == 0
    assert "Traceback" not in capsys.readouterr().err
    summary = json.loads((out / "smooth.json").read_text())
    assert summary["pair"] == {"fv": fv, "lv": lv}
    (result,) = summary["estimators"]
    assert result["corrections"] > 0
    # Scored against both robots' truth, at every estimate and track sample.
    assert math.isfinite(result["rmse_m"])
    assert math.isfinite(result["track_rmse_m"])
    assert not {"unscored_estimates", "unscored_track"} & set(result)
    assert digest(bag) == before


def test_without_flags_the_suggested_map_smooths_the_fleet(
    fleet_bag: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Three robots and no pair named: every robot's track, each scored against its motion-capture truth."""
    bag = fleet_bag("bag")
    map_path = tmp_path / "map.toml"
    suggest(bag, map_path, capsys)
    assert main(["smooth", str(bag), "--topics", str(map_path), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "fleet.json").read_text())
    assert [s["vehicle"] for s in summary["scores"]] == ["robot1", "robot2", "robot3"]
    assert summary["unranged"] == []


def test_naming_only_the_follower_names_the_leader_to_give(
    fleet_bag: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = fleet_bag("bag")
    map_path = tmp_path / "map.toml"
    suggest(bag, map_path, capsys)
    argv = ["smooth", str(bag), "--topics", str(map_path), "--fv", "robot2", "--out", str(tmp_path / "out")]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("coopnav smooth: error: cannot tell the leader from the log: no status reports name it;")
    assert "ranges between robot1-robot2 (20), robot1-robot3 (20), robot2-robot3 (20)" in err[0]
    assert not (tmp_path / "out").exists()


def test_unmatched_ids_are_marked_todo() -> None:
    odom = "nav_msgs/msg/Odometry"
    types = {"/robot1/odom": odom, "/robot2/odom": odom, RANGE_TOPIC: "ros_acomms_msgs/msg/AcousticRange"}
    text = suggest_topic_map(types, {RANGE_TOPIC: (1, 2, 9)}).to_toml()
    assert (
        'modems = {1 = "robot1", 2 = "robot2", 9 = "modem_9"}  # TODO: modem_9: no vehicle\'s name (robot1, robot2) '
        "ends in that id; rename each after its vehicle, or after the beacon it is"
    ) in text


OLD_MODEMS = 'modems = {1 = "modem_1", 2 = "modem_2", 3 = "modem_3"}'  # what inspect suggested before issue 13


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_a_misnamed_modems_table_gets_the_table_that_works(
    fmt: str, fleet_bag: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = fleet_bag(fmt)
    map_path = tmp_path / "map.toml"
    text = suggest(bag, map_path, capsys)
    named = 'modems = {1 = "robot1", 2 = "robot2", 3 = "robot3"}'
    map_path.write_text(text.replace(named, OLD_MODEMS), encoding="utf-8")
    out = tmp_path / "out"
    argv = ["smooth", str(bag), "--topics", str(map_path), "--lv", "robot1", "--fv", "robot2", "--out", str(out)]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == (
        "coopnav smooth: error: no usable range between 'robot2' and 'robot1' in the log: the ranges on "
        f"{RANGE_TOPIC} are between modem ids 1, 2, 3, which the modems table of the topic map {map_path} names 1 = "
        '"modem_1", 2 = "modem_2", 3 = "modem_3", not after the vehicles with DR (robot1, robot2, robot3); '
        f"set {named} in its [[ranges]] table for '{RANGE_TOPIC}'"
    )
    assert not out.exists()
    # The table the error gives, put where it says, smooths.
    map_path.write_text(text.replace(OLD_MODEMS, named), encoding="utf-8")
    assert main(argv) == 0
    assert json.loads((out / "smooth.json").read_text())["estimators"][0]["corrections"] > 0


@pytest.mark.parametrize(
    ("ids", "vehicles", "expected"),
    [
        ((1, 2, 3), ("robot1", "robot2", "robot3"), {1: "robot1", 2: "robot2", 3: "robot3"}),
        ((1, 2), ("auv01", "auv02"), {1: "auv01", 2: "auv02"}),
        ((1, 7), ("robot1", "boat1"), {1: None, 7: None}),  # two names end in 1: only the user can say
        ((4,), ("alpha", "bravo"), {4: None}),
    ],
)
def test_modem_ids_match_the_number_a_name_ends_in(
    ids: tuple[int, ...], vehicles: tuple[str, ...], expected: dict[int, str | None]
) -> None:
    assert match_modems(ids, vehicles) == expected


def test_marine_and_pose_types_get_the_role_their_type_allows() -> None:
    """NavSts is DR and PoseStamped truth whatever their names; a twist is DR only where no pose type is."""
    types = {
        "/auv1/nav/nav_sts": msgdefs.AUV_NAVSTS,
        "/auv1/pose": msgdefs.POSE_STAMPED,
        "/auv2/odom": msgdefs.ODOMETRY,
        "/auv2/a_twist": msgdefs.TWIST_STAMPED,  # sorts first by name: the pose type must still win
        "/auv3/twist": msgdefs.TWIST_STAMPED,
    }
    suggestion = suggest_topic_map(types, {})
    assert suggestion.topic_map is not None
    got = {v.name: (v.dr, v.truth) for v in suggestion.topic_map.vehicles}
    assert got == {
        "auv1": ("/auv1/nav/nav_sts", "/auv1/pose"),
        "auv2": ("/auv2/odom", None),
        "auv3": ("/auv3/twist", None),
    }
    assert suggestion.notes == ("/auv2/a_twist (TwistStamped) left out: /auv2/odom is already auv2's dr",)

"""The topic map's ``[truth.NAME] tum``: a bag without truth topics is scored against TUM files beside it."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import pytest
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.cli.main import main
from coopnav.errors import ConfigError, LogFormatError
from coopnav.io.bags import BagWriter, load_topic_map, topic_map_from_mapping
from coopnav.io.formats.tum import format_tum
from coopnav.io.log import read_log
from coopnav.io.parsing import parse_toml
from coopnav.messages import GroundTruth

SAMPLE = Path(__file__).parents[3] / "datasets" / "sample-ftl" / "mission.bag"


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    """The sample with its truth (``with.bag``), without (``without.bag``) plus a map naming TUM truth of it."""
    root = tmp_path_factory.mktemp("tum_truth")
    records = read_log(SAMPLE).records
    for name, keep in (("with.bag", records), ("without.bag", [r for r in records if not isinstance(r, GroundTruth)])):
        with BagWriter(root / name, {}) as writer:
            for r in keep:
                writer.write(r)
    (root / "truth").mkdir()
    for vehicle in ("fv", "lv"):
        truth = [r for r in records if isinstance(r, GroundTruth) and r.vehicle == vehicle]
        (root / "truth" / f"{vehicle}.tum").write_text(format_tum(truth))
    embedded = read_log(root / "without.bag").topic_map
    assert embedded is not None
    tables = '\n[truth.fv]\ntum = "truth/fv.tum"\n\n[truth.lv]\ntum = "truth/lv.tum"\n'
    (root / "map.toml").write_text(embedded.to_toml() + tables)
    return root / "with.bag", root / "without.bag", root / "map.toml"


def test_tum_truth_is_read_as_enu(tmp_path: Path) -> None:
    """A hand-written TUM pose: x east, y north, z up, yaw counter-clockwise from east; coopnav's NED from it."""
    bag = tmp_path / "dr.bag"
    with BagWriter(bag, {}) as writer:
        for r in read_log(SAMPLE).records[:50]:
            if not isinstance(r, GroundTruth):
                writer.write(r)
    yaw = math.radians(30.0)  # 30 deg left of east: heading 60 deg (east of north)
    (tmp_path / "fv.tum").write_text(
        f"# t x y z qx qy qz qw\n5.0 3.0 4.0 -2.0 0 0 {math.sin(yaw / 2)} {math.cos(yaw / 2)}\n"
    )
    embedded = read_log(bag).topic_map
    assert embedded is not None
    (tmp_path / "map.toml").write_text(embedded.to_toml() + '\n[truth.fv]\ntum = "fv.tum"\n')
    log = read_log(bag, load_topic_map(tmp_path / "map.toml"))
    (pose,) = log.of_type(GroundTruth)
    assert (pose.t, pose.vehicle, pose.north, pose.east, pose.depth) == (5.0, "fv", 4.0, 3.0, 2.0)
    assert pose.heading == pytest.approx(math.radians(60.0), abs=float_tolerance(math.pi, 4 * LIBM_ULPS))
    assert log.report.frames[str(tmp_path / "fv.tum")] == "enu"


def test_a_bag_without_truth_topics_is_scored_against_the_tum_files(
    logs: tuple[Path, Path, Path], tmp_path: Path
) -> None:
    with_truth, without, map_path = logs
    topic, tum = tmp_path / "topic", tmp_path / "tum"
    assert main(["smooth", str(with_truth), "--fleet", "--out", str(topic)]) == 0
    assert main(["smooth", str(without), "--topics", str(map_path), "--fleet", "--out", str(tum)]) == 0
    a, b = (json.loads((d / "fleet.json").read_text()) for d in (topic, tum))
    assert [s["vehicle"] for s in b["scores"]] == ["fv", "lv"]
    # The TUM files hold the truth's positions exactly (repr): the same scores to the digit. Only the
    # heading goes through a quaternion, and no score uses it.
    assert b["scores"] == a["scores"]
    assert b["pairs"]["links"] == a["pairs"]["links"]
    # The files are inputs: hashed in fleet.json.
    digests = b["inputs"]["truth_files"]
    assert sorted(digests) == ["fv", "lv"]
    for vehicle, entry in digests.items():
        tum_file = map_path.parent / "truth" / f"{vehicle}.tum"
        assert entry == {
            "path": str(tum_file),
            "sha256": {tum_file.name: hashlib.sha256(tum_file.read_bytes()).hexdigest()},
        }
    assert a["inputs"]["truth_files"] == {}


def test_the_truth_files_are_inputs_out_keeps_clear_of(
    logs: tuple[Path, Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    """``--out`` the truth files' directory, even with ``--overwrite``, is refused: inputs are never replaced."""
    _, without, map_path = logs
    holding = map_path.parent / "truth"
    before = {p.name: p.read_bytes() for p in holding.iterdir()}
    argv = ["smooth", str(without), "--topics", str(map_path), "--fleet", "--out", str(holding), "--overwrite"]
    assert main(argv) == 1
    assert str(holding / "fv.tum") in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in holding.iterdir()} == before


def test_the_map_writes_its_truth_files_back(logs: tuple[Path, Path, Path]) -> None:
    _, _, map_path = logs
    tmap = load_topic_map(map_path)
    assert [(f.vehicle, f.path) for f in tmap.truth_files] == [
        ("fv", map_path.parent / "truth" / "fv.tum"),
        ("lv", map_path.parent / "truth" / "lv.tum"),
    ]
    assert topic_map_from_mapping(parse_toml(tmap.to_toml(), "the map")) == tmap


@pytest.mark.parametrize(
    ("tables", "match"),
    [
        ('[truth.ghost]\ntum = "g.tum"\n', r"truth\.ghost: no vehicle 'ghost' in the map \(vehicles: fv, lv\); add"),
        ('[truth.fv]\npath = "f.tum"\n', r"truth\.fv: unknown key 'path'; a truth table has tum"),
        ("[truth.fv]\ntum = 3\n", r"truth\.fv\.tum=3: give the TUM file's path as a string"),
    ],
)
def test_a_bad_truth_table_is_one_line(logs: tuple[Path, Path, Path], tmp_path: Path, tables: str, match: str) -> None:
    _, without, _ = logs
    embedded = read_log(without).topic_map
    assert embedded is not None
    path = tmp_path / "map.toml"
    path.write_text(embedded.to_toml() + "\n" + tables)
    with pytest.raises(ConfigError, match=match):
        load_topic_map(path)


def test_a_vehicle_with_a_truth_topic_takes_no_tum_file(logs: tuple[Path, Path, Path], tmp_path: Path) -> None:
    with_truth, _, _ = logs
    embedded = read_log(with_truth).topic_map
    assert embedded is not None
    path = tmp_path / "map.toml"
    path.write_text(embedded.to_toml() + '\n[truth.fv]\ntum = "fv.tum"\n')
    with pytest.raises(ConfigError, match=r"truth\.fv: the vehicle has the truth topic '/coopnav/fv/truth' too"):
        load_topic_map(path)


def test_a_missing_tum_file_is_named(logs: tuple[Path, Path, Path], tmp_path: Path) -> None:
    _, without, map_path = logs
    moved = tmp_path / "map.toml"
    moved.write_text(map_path.read_text())  # the relative paths now point into tmp_path, where no file is
    with pytest.raises(LogFormatError, match=rf"{tmp_path / 'truth' / 'fv.tum'}"):
        read_log(without, load_topic_map(moved))

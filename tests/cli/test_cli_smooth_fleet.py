"""``coopnav smooth`` of a whole fleet: a log of more than two vehicles (or ``--fleet``) gives every vehicle's track."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from filetree import digest
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.cli.main import main
from coopnav.io.formats.tum import read_tum
from sim.cli_run import simulate
from sim.scenario import SCENARIOS_DIR, load_scenario

SAMPLE = Path(__file__).parents[2] / "datasets" / "sample-ftl" / "mission.bag"


@pytest.fixture(scope="module")
def fleet_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Five minutes of the bundled eight-AUV fleet."""
    root = tmp_path_factory.mktemp("fleet")
    scenario = load_scenario(SCENARIOS_DIR / "fleet-8.toml").with_overrides(duration_s=300, seed=3)
    simulate(scenario, root, show_progress=False, log_format="bag")
    return root / "mission.bag"


@pytest.fixture(scope="module")
def smoothed(fleet_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("smoothed") / "out"
    before = digest(fleet_log)
    assert main(["smooth", str(fleet_log), "--out", str(out)]) == 0
    assert digest(fleet_log) == before
    return out


def test_a_fleet_log_without_flags_scores_every_vehicle(smoothed: Path) -> None:
    summary = json.loads((smoothed / "fleet.json").read_text())
    vehicles = [f"auv{k}" for k in range(1, 9)]
    assert summary["vehicles"] == vehicles
    assert [s["vehicle"] for s in summary["scores"]] == vehicles
    assert summary["ranges_used"] > 0
    assert summary["inputs"]["log"]["sha256"]
    assert "origin priors" in summary["gauge"]
    # Ranges fix the fleet's shape: after the one fleet alignment every track is closer to the truth than its DR.
    for score in summary["scores"]:
        assert score["aligned_rmse_m"] < score["dr_rmse_m"], score
    assert sorted(p.name for p in (smoothed / "tracks").iterdir()) == sorted(
        f"{v}.{ext}" for v in vehicles for ext in ("csv", "tum")
    )


def test_the_tum_track_is_the_csv_track_in_enu(smoothed: Path) -> None:
    """``evo`` reads the TUM file: east, north, up; read back through coopnav's TUM reader it is the CSV's NED."""
    with (smoothed / "tracks" / "auv3.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    poses = read_tum(smoothed / "tracks" / "auv3.tum", "auv3")
    assert len(poses) == len(rows)
    for row, pose in zip(rows, poses, strict=True):
        # Both are printed with repr (exact), and the TUM side goes through one axis swap: exact too.
        assert pose.t == float(row["t"])
        assert pose.north == float(row["north"])
        assert pose.east == float(row["east"])
        # The heading goes through a quaternion and back: a few roundings of sin, cos and atan2.
        gap = math.remainder(pose.heading - float(row["heading"]), math.tau)
        assert abs(gap) <= float_tolerance(math.pi, 4 * LIBM_ULPS), gap


def test_fleet_on_a_pair_log_gives_both_tracks(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["smooth", str(SAMPLE), "--fleet", "--out", str(out)]) == 0
    assert sorted(json.loads((out / "fleet.json").read_text())["vehicles"]) == ["fv", "lv"]


@pytest.mark.parametrize("flag", [["--estimator", "ekf"], ["--calibrate", "off"], ["--bag", "full"]])
def test_pair_view_flags_are_refused_in_the_fleet_view(
    flag: list[str], fleet_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["smooth", str(fleet_log), *flag, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert f"{flag[0]} applies to the pair view, but this run smooths the whole fleet" in err[0]
    assert not out.exists()


def test_naming_a_pair_keeps_the_pair_view(fleet_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    argv = ["smooth", str(fleet_log), "--lv", "auv1", "--fv", "auv2", "--estimator", "closed-form"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "smooth.json").exists()
    assert not (out / "fleet.json").exists()

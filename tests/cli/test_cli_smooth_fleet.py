"""``coopnav smooth`` of a whole fleet: a log of more than two vehicles (or ``--fleet``) gives every vehicle's track."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from filetree import digest
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.cli.main import main
from coopnav.eval import Truth
from coopnav.io.bags.beacons import link_key
from coopnav.io.formats.tum import read_tum
from coopnav.io.log import read_log
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement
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


@pytest.mark.parametrize("flag", [["--estimator", "ekf"], ["--bag", "full"]])
def test_pair_view_flags_are_refused_in_the_fleet_view(
    flag: list[str], fleet_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["smooth", str(fleet_log), *flag, "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert f"{flag[0]} applies to the pair view, but this run smooths the whole fleet" in err[0]
    assert not out.exists()


def test_without_beacons_the_fleet_keeps_the_stated_noise_and_says_why(
    fleet_log: Path, smoothed: Path, tmp_path: Path
) -> None:
    summary = json.loads((smoothed / "fleet.json").read_text())
    assert summary["calibration"] is None
    assert summary["calibration_note"].startswith("not calibrated: no fixed beacon")
    out = tmp_path / "off"
    assert main(["smooth", str(fleet_log), "--calibrate", "off", "--out", str(out)]) == 0
    held = json.loads((out / "fleet.json").read_text())
    assert held["calibration"] is None
    assert held["config"]["calibrate"] == "off"


def test_naming_a_pair_keeps_the_pair_view(fleet_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    argv = ["smooth", str(fleet_log), "--lv", "auv1", "--fv", "auv2", "--estimator", "closed-form"]
    assert main([*argv, "--out", str(out)]) == 0
    assert (out / "smooth.json").exists()
    assert not (out / "fleet.json").exists()


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_every_ranged_pair_has_its_relative_track(fleet_log: Path, smoothed: Path) -> None:
    """``pairs/a~b.csv``: the pair view's columns, ``b - a`` the two tracks' difference, scored in fleet.json."""
    log = read_log(fleet_log)
    links = sorted({link_key(r.src, r.dst) for r in log.of_type(RangeMeasurement)})
    summary = json.loads((smoothed / "fleet.json").read_text())
    entries = summary["pairs"]["links"]
    assert [e["link"] for e in entries] == links
    assert sorted(p.name for p in (smoothed / "pairs").iterdir()) == [f"{link}.csv" for link in links]
    truth = Truth.from_records(log.records)
    for entry in entries:
        fv, lv = entry["link"].split("~")
        assert (entry["fv"], entry["lv"], entry["file"]) == (fv, lv, f"pairs/{entry['link']}.csv")
        rows, a, b = (
            _csv(smoothed / entry["file"]),
            _csv(smoothed / "tracks" / f"{fv}.csv"),
            _csv(smoothed / "tracks" / f"{lv}.csv"),
        )
        assert list(rows[0]) == ["t", "t_rel_s", "lv_north_m", "lv_east_m", "fv_north_m", "fv_east_m",
                                 "cov_nn", "cov_ne", "cov_ee"]  # fmt: skip
        t = np.array([float(r["t"]) for r in rows])
        rel = np.array([[float(r["lv_north_m"]) - float(r["fv_north_m"]), float(r["lv_east_m"]) - float(r["fv_east_m"])]
                        for r in rows])  # fmt: skip
        tracks = np.array([[float(y["north"]) - float(x["north"]), float(y["east"]) - float(x["east"])]
                           for x, y in zip(a, b, strict=True)])  # fmt: skip
        # One subtraction and one addition apart, on positions of a few km at most.
        np.testing.assert_allclose(rel, tracks, rtol=0.0, atol=float_tolerance(float(np.abs(tracks).max()) + 5e3, 4))
        cov = np.array([[float(r["cov_nn"]), float(r["cov_ne"]), float(r["cov_ee"])] for r in rows])
        assert np.all(cov[:, 0] > 0.0)
        assert np.all(cov[:, 0] * cov[:, 2] > cov[:, 1] ** 2)
        ref = truth.relative(lv, fv, t)
        assert ref is not None
        errors = np.hypot(*(rel[ref.inside] - ref.values).T)
        # The CSV prints repr (exact): the file's score is the one written, but for the sum's rounding.
        rounding = float_tolerance(1.0, 4 * len(errors))
        assert entry["track_rmse_m"] == pytest.approx(float(np.sqrt(np.mean(errors**2))), rel=rounding)
        assert entry["track_max_m"] == pytest.approx(float(errors.max()), rel=rounding)


def test_relative_times_count_from_the_logs_start_in_both_views(tmp_path: Path) -> None:
    """One origin for ``t_rel_s``: the log's first record, here truth 7.5 s before any DR (the tracks' start)."""
    log = tmp_path / "late_dr.jsonl"
    records = read_log(SAMPLE).records
    start = min(r.t for r in records if isinstance(r, GroundTruth))
    late = start + 7.5
    with MissionLogWriter(log, {}) as writer:
        for r in records:
            if not (isinstance(r, NavSample | RangeMeasurement) and r.t < late):
                writer.write(r)
    fleet, pair = tmp_path / "fleet", tmp_path / "pair"
    assert main(["smooth", str(log), "--fleet", "--out", str(fleet)]) == 0
    assert main(["smooth", str(log), "--fv", "fv", "--lv", "lv", "--estimator", "closed-form", "--bag", "none",
                 "--out", str(pair)]) == 0  # fmt: skip
    for rows in (_csv(fleet / "tracks" / "fv.csv"), _csv(fleet / "pairs" / "fv~lv.csv"),
                 _csv(pair / "closed-form" / "trajectories.csv")):  # fmt: skip
        assert float(rows[0]["t"]) >= late
        assert float(rows[0]["t"]) - float(rows[0]["t_rel_s"]) == start
    assert json.loads((fleet / "fleet.json").read_text())["time"]["t0_stamp_s"] == start
    assert json.loads((pair / "smooth.json").read_text())["time"]["t0_stamp_s"] == start

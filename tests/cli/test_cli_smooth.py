"""``coopnav smooth``: outputs of sim bags and JSONL logs, the pair, protection of the log, one-line errors."""

from __future__ import annotations

import csv
import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from coopnav.cli import smooth_run as smooth_cli
from coopnav.cli.main import main
from coopnav.cli.smooth_run import find_pair, write_outputs
from coopnav.errors import ConfigError, OutputError
from coopnav.estimators import registry
from coopnav.estimators.protocol import Pair
from coopnav.io.bags import BagWriter
from coopnav.io.estimatorfile import estimator_configs_from_file
from coopnav.io.log import MissionLog, ReadReport, read_log
from coopnav.io.publish import claim_output
from coopnav.messages import (
    ESTIMATE_STATUSES,
    GroundTruth,
    Message,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
)
from coopnav.pipeline.replay import replay_log
from sim.cli_run import simulate
from sim.scenario import SCENARIOS_DIR, load_scenario

PER_ESTIMATOR = ["corrections.csv", "smoothed.bag", "trajectories.csv"]
SCORE_KEYS = {"rmse_m", "median_m", "max_m", "final_m", "track_rmse_m", "track_max_m"}


@dataclass(frozen=True)
class Logs:
    """The logs every test here reads (never writes)."""

    bag: Path
    jsonl: Path
    no_ranges: Path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Logs:
    root = tmp_path_factory.mktemp("smooth-logs")
    drift = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=600, seed=11)
    simulate(drift, root / "bag", show_progress=False, log_format="bag")
    simulate(drift, root / "jsonl", show_progress=False, log_format="jsonl")
    quiet = load_scenario(SCENARIOS_DIR / "thesis-correction.toml").with_overrides(duration_s=60)
    simulate(quiet, root / "quiet", show_progress=False, log_format="jsonl")
    return Logs(root / "bag" / "mission.bag", root / "jsonl" / "mission.jsonl", root / "quiet" / "mission.jsonl")


def fingerprint(path: Path) -> tuple[bytes, int]:
    return path.read_bytes(), path.stat().st_mtime_ns


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def tree(path: Path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("coopnav smooth: error: ")
    return err[0]


# --- end to end ------------------------------------------------------------------------------------


def test_every_estimator_on_a_sim_bag(logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = fingerprint(logs.bag)
    out = tmp_path / "out"
    assert main(["smooth", str(logs.bag), "--estimator", "all", "--out", str(out), "--bag", "full"]) == 0
    assert fingerprint(logs.bag) == before
    stdout = capsys.readouterr().out.splitlines()
    # A header, one row per estimator, then the "wrote" line.
    assert len(stdout) == 2 + len(registry.names())
    assert stdout[0].split()[:5] == ["estimator", "ranges_used", "estimates", "corrections", "wall_s"]
    assert [line.split()[0] for line in stdout[1:-1]] == list(registry.names())
    assert stdout[-1].startswith(f"wrote {out}/")
    # fg-batch calibrates by default and writes its calibrated config too.
    assert tree(out) == sorted(["smooth.json", "smooth.png", *registry.names(), "fg-batch/calibrated.toml",
                                *(f"{n}/{f}" for n in registry.names() for f in PER_ESTIMATOR)])  # fmt: skip
    assert estimator_configs_from_file(out / "fg-batch" / "calibrated.toml")["fg-isam2"].calibrate == "off"
    assert (out / "smooth.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    summary = json.loads((out / "smooth.json").read_text())
    assert summary["log"] == str(logs.bag)
    assert summary["pair"] == {"fv": "fv", "lv": "lv"}
    assert list(summary["calibration"]) == ["fg-batch"]
    assert "range_sigma.fv~lv" in summary["calibration"]["fg-batch"]["estimates"]
    assert isinstance(summary["read_report"], list)
    assert [s["estimator"] for s in summary["estimators"]] == list(registry.names())

    log = read_log(logs.bag)
    n_ranges = len(log.of_type(RangeMeasurement))
    assert n_ranges == 16  # seed 11, 600 s
    for s in summary["estimators"]:
        name = s["estimator"]
        assert set(s) == {"estimator", "ranges_used", "estimates", "corrections", "wall_s"} | SCORE_KEYS
        r = replay_log(log.records, name, Pair())
        assert s["estimates"] == len(r.estimates)
        assert s["ranges_used"] == r.ranges_used
        assert 0 < s["ranges_used"] <= n_ranges
        assert s["rmse_m"] == pytest.approx(r.summary()["rmse_m"], rel=1e-12)

        corrections = csv_rows(out / name / "corrections.csv")
        assert len(corrections) == len(r.estimates)
        assert list(corrections[0]) == ["t", "t_rel_s", "offset_north_m", "offset_east_m", "cov_nn", "cov_ne",
                                        "cov_ee", "status", "true_north_m", "true_east_m", "error_m"]  # fmt: skip
        assert {c["status"] for c in corrections} <= set(ESTIMATE_STATUSES)
        np.testing.assert_allclose([float(c["offset_east_m"]) for c in corrections],
                                   [e.offset_east for e in r.estimates], rtol=1e-12)  # fmt: skip
        assert r.correction is not None
        assert r.correction.unscored == 0
        np.testing.assert_allclose([float(c["error_m"]) for c in corrections], r.correction.errors, rtol=1e-12)

        trajectories = csv_rows(out / name / "trajectories.csv")
        assert len(trajectories) == len(r.lv_track)
        assert list(trajectories[0]) == ["t", "t_rel_s", "lv_north_m", "lv_east_m", "fv_north_m", "fv_east_m",
                                         "cov_nn", "cov_ne", "cov_ee"]  # fmt: skip
        np.testing.assert_allclose([float(row["lv_north_m"]) for row in trajectories], r.lv_track.north, rtol=1e-12)

        bag = read_log(out / name / "smoothed.bag")
        assert bag.metadata["generator"] == "coopnav smooth"
        assert bag.metadata["estimator"] == name
        assert bag.metadata["source"] == str(logs.bag)
        assert bag.metadata["bag"] == "full"
        navs = bag.of_type(NavSample)
        lv = np.array([(m.t, m.north, m.east) for m in navs if m.vehicle == "lv"])
        fv = np.array([(m.t, m.north, m.east) for m in navs if m.vehicle == "fv"])
        assert {m.vehicle for m in navs} == {"lv", "fv"}
        for got, track in ((lv, r.lv_track), (fv, r.fv_track)):
            np.testing.assert_allclose(got, np.column_stack([track.t, track.positions]), atol=1e-9)
        estimates = bag.of_type(RelativeEstimate)
        assert len(estimates) == len(r.estimates)
        np.testing.assert_allclose([e.offset_north for e in estimates], [e.offset_north for e in r.estimates],
                                   atol=1e-9)  # fmt: skip
        assert not bag.of_type(RangeMeasurement)
        assert not bag.of_type(GroundTruth)


def test_default_estimator_on_a_jsonl_log(logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = fingerprint(logs.jsonl)
    out = tmp_path / "out"
    assert main(["smooth", str(logs.jsonl), "--out", str(out)]) == 0
    assert fingerprint(logs.jsonl) == before
    stdout = capsys.readouterr().out.splitlines()
    assert len(stdout) == 3
    assert stdout[1].split()[0] == "fg-batch"
    expected = ["smooth.json", "smooth.png", "fg-batch", "fg-batch/calibrated.toml"]
    assert tree(out) == sorted([*expected, *(f"fg-batch/{f}" for f in PER_ESTIMATOR)])
    summary = json.loads((out / "smooth.json").read_text())
    (fg,) = summary["estimators"]
    assert fg["estimator"] == "fg-batch"
    assert fg["rmse_m"] < 3.0  # measured 1.40 m on this seed
    rows = csv_rows(out / "fg-batch" / "corrections.csv")
    assert len(rows) == fg["estimates"] == 16
    bag = read_log(out / "fg-batch" / "smoothed.bag")  # compact by default: the tracks only
    assert {m.vehicle for m in bag.of_type(NavSample)} == {"lv", "fv"}
    assert bag.metadata["bag"] == "compact"
    assert not bag.of_type(RelativeEstimate)


def test_repeated_estimators_run_once(logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["smooth", str(logs.jsonl), "--estimator", "ekf", "--estimator", "closed-form",
                 "--estimator", "ekf", "--out", str(out)]) == 0  # fmt: skip
    summary = json.loads((out / "smooth.json").read_text())
    assert [s["estimator"] for s in summary["estimators"]] == ["ekf", "closed-form"]
    assert len(capsys.readouterr().out.splitlines()) == 4


def test_default_out_is_beside_the_working_directory(
    logs: Logs, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["smooth", str(logs.jsonl), "--estimator", "closed-form"]) == 0
    assert (tmp_path / "smooth-mission" / "closed-form" / "smoothed.bag").is_file()
    assert capsys.readouterr().out.splitlines()[-1].startswith("wrote smooth-mission/")


def test_a_log_without_truth_is_smoothed_unscored(
    logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = read_log(logs.bag)
    path = tmp_path / "no-truth.bag"
    with BagWriter(path, dict(source.metadata)) as bag:
        for rec in source.records:
            if not isinstance(rec, GroundTruth):
                bag.write(rec)
    out = tmp_path / "out"
    assert main(["smooth", str(path), "--estimator", "fg-batch", "--estimator", "ekf", "--out", str(out)]) == 0
    summary = json.loads((out / "smooth.json").read_text())
    for s in summary["estimators"]:
        assert set(s) == {"estimator", "ranges_used", "estimates", "corrections", "wall_s"}
    assert list(csv_rows(out / "ekf" / "corrections.csv")[0]) == ["t", "t_rel_s", "offset_north_m", "offset_east_m",
                                                                   "cov_nn", "cov_ne", "cov_ee", "status"]  # fmt: skip
    assert (out / "smooth.png").stat().st_size > 0


def test_out_holding_the_log_is_refused_even_with_overwrite(
    logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "mission.bag"
    shutil.copy2(logs.bag, log)
    before = fingerprint(log)
    for extra in ([], ["--overwrite"]):
        assert main(["smooth", str(log), "--out", str(tmp_path), *extra]) == 1
        expected = f"--out {tmp_path} holds the input {log}; choose a directory that does not"
        assert one_error_line(capsys) == f"coopnav smooth: error: {expected}"
    assert fingerprint(log) == before
    assert tree(tmp_path) == ["mission.bag"]


def test_out_naming_a_file_is_a_one_line_error(logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "taken"
    target.write_text("mine\n")
    assert main(["smooth", str(logs.jsonl), "--out", str(target)]) == 1
    expected = f"coopnav smooth: error: --out {target} exists and is not a directory; choose a directory path"
    assert one_error_line(capsys) == expected
    assert target.read_text() == "mine\n"


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), OutputError("cannot write a figure")])
def test_outputs_are_all_or_nothing(
    error: Exception, logs: Logs, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("earlier\n")

    def fail(*_: object, **__: object) -> bytes:
        raise error

    monkeypatch.setattr(smooth_cli, "figure_bytes", fail)
    assert main(["smooth", str(logs.jsonl), "--estimator", "all", "--out", str(out), "--overwrite"]) == 1
    line = one_error_line(capsys)
    assert ("No space left on device" if isinstance(error, OSError) else "cannot write a figure") in line
    assert tree(tmp_path) == ["out", "out/keep.txt"]  # the earlier run's output whole, no staging left behind
    assert capsys.readouterr().out == ""


# --- one-line errors -------------------------------------------------------------------------------


def test_missing_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("nope.bag", "nope.jsonl"):
        assert main(["smooth", str(tmp_path / name), "--out", str(tmp_path / "out")]) == 1
        assert f"cannot read {tmp_path / name}" in one_error_line(capsys)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("name", "text", "expected"), [
    ("bad.bag", "not a bag at all\n", "cannot read the bag"),
    ("bad.jsonl", '{"half": \n', "not a coopnav mission log"),
])  # fmt: skip
def test_corrupt_log(name: str, text: str, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / name
    path.write_text(text)
    assert main(["smooth", str(path), "--out", str(tmp_path / "out")]) == 1
    assert expected in one_error_line(capsys)
    assert path.read_text() == text
    assert not (tmp_path / "out").exists()


def test_log_without_ranges(logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert not read_log(logs.no_ranges).of_type(RangeMeasurement)
    assert main(["smooth", str(logs.no_ranges), "--out", str(tmp_path / "out")]) == 1
    assert one_error_line(capsys).endswith(f"{logs.no_ranges}: the log has no ranges; nothing to smooth")
    assert not (tmp_path / "out").exists()


def test_a_named_vehicle_not_in_the_log(logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Named as not in the log, with the vehicles there, not as a pair without ranges (issue 14).
    assert main(["smooth", str(logs.jsonl), "--fv", "ghost", "--out", str(tmp_path / "out")]) == 1
    assert "--fv 'ghost' is not a vehicle in the log (vehicles with DR: fv, lv)" in one_error_line(capsys)
    assert not (tmp_path / "out").exists()


def test_unknown_estimator_exits_2_listing_the_choices(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["smooth", str(tmp_path / "x.bag"), "--estimator", "kalman"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--estimator: invalid choice: 'kalman'" in err
    assert all(name in err for name in (*registry.names(), "all"))


# --- the pair --------------------------------------------------------------------------------------


def make_log(records: list[Message], metadata: dict[str, object] | None = None) -> MissionLog:
    return MissionLog(Path("made.bag"), metadata or {}, tuple(records), None, ReadReport())


def nav(vehicle: str) -> NavSample:
    return NavSample(0.0, vehicle, 0.0, 0.0, 5.0, 0.0, 1.0)


def report(vehicle: str) -> StatusReport:
    return StatusReport(0.0, 1.0, vehicle, 0.0, 0.0, 5.0, 0.0, 1.0)


def test_pair_from_the_status_reports() -> None:
    log = make_log([nav("alpha"), nav("bravo"), report("bravo"), report("bravo")])
    assert find_pair(log, None, None) == Pair(fv="alpha", lv="bravo")


def test_pair_of_a_sim_log(logs: Logs) -> None:
    assert find_pair(read_log(logs.bag), None, None) == Pair(fv="fv", lv="lv")


@pytest.mark.parametrize("reports", [[], ["alpha", "bravo"]])
def test_ambiguous_leader_asks_for_lv(reports: list[str]) -> None:
    log = make_log([nav("alpha"), nav("bravo"), *map(report, reports)])
    # What the log says, the vehicles and their ranges, and the flags to add (issue 13).
    found = "status reports come from alpha, bravo" if reports else "no status reports name it"
    with pytest.raises(ConfigError, match=rf"cannot tell the leader from the log: {found}; vehicles with DR: alpha, "
                                          r"bravo; ranges between none; give --lv alpha --fv bravo$"):  # fmt: skip
        find_pair(log, None, None)


def test_ambiguous_follower_asks_for_fv() -> None:
    log = make_log([nav("alpha"), nav("bravo"), nav("charlie"), report("alpha")])
    with pytest.raises(ConfigError, match=r"other than 'alpha': bravo, charlie; ranges between none; give --fv bravo$"):
        find_pair(log, None, None)
    assert find_pair(log, None, "charlie") == Pair(fv="charlie", lv="alpha")


def test_flags_override_the_log() -> None:
    log = make_log([nav("alpha"), nav("bravo"), report("bravo")])
    assert find_pair(log, "alpha", None) == Pair(fv="bravo", lv="alpha")
    assert find_pair(log, "alpha", "bravo") == Pair(fv="bravo", lv="alpha")
    with pytest.raises(ConfigError, match=r"--lv 'x' is not a vehicle in the log \(vehicles found: none\)"):
        find_pair(make_log([]), "x", "y")
    with pytest.raises(ConfigError, match="name two different vehicles"):
        find_pair(log, "alpha", "alpha")


def test_pair_from_the_scenario_without_status_reports() -> None:
    scenario = {"vehicle": [{"name": "auv7", "role": "ftl"}, {"name": "auv1", "role": "leader"}]}
    log = make_log([nav("auv1"), nav("auv7")], {"generator": "coopnav sim", "scenario": scenario})
    assert find_pair(log, None, None) == Pair(fv="auv7", lv="auv1")
    # Status reports, where there are any, say it first.
    assert find_pair(make_log([nav("auv1"), nav("auv7"), report("auv7")], {"scenario": scenario}), None, None) == Pair(
        fv="auv1", lv="auv7"
    )


def test_estimates_after_the_truth_ends_have_empty_truth_cells(logs: Logs, tmp_path: Path) -> None:
    """The LV's truth cut at 300 s: later corrections are written, their truth and error left empty."""
    log = read_log(logs.jsonl)
    kept = tuple(r for r in log.records if not (isinstance(r, GroundTruth) and r.vehicle == "lv" and r.t > 300.0))
    cut = MissionLog(log.path, log.metadata, kept, None, ReadReport())
    result = replay_log(cut.records, "closed-form", Pair())
    assert result.correction is not None
    late = sum(e.t > 300.0 for e in result.estimates)
    assert late > 0
    assert result.correction.unscored == late
    with claim_output(tmp_path / "out") as out:
        summary = write_outputs(out, cut, [result])
    assert summary["estimators"][0]["unscored_estimates"] == late
    rows = csv_rows(tmp_path / "out" / "closed-form" / "corrections.csv")
    assert [row["error_m"] == "" for row in rows] == [e.t > 300.0 for e in result.estimates]
    scored = [float(row["error_m"]) for row in rows if row["error_m"]]
    np.testing.assert_array_equal(scored, result.correction.errors)


def test_config_file_sets_and_records_each_estimators_settings(
    logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "est.toml"
    config.write_text("[estimator.fg-batch.prior]\norigin_sigma_m = 50.0\n\n[estimator.ekf.gate]\nprobability = 0.99\n")
    out = tmp_path / "out"
    # Without --estimator, the estimators the file sets run.
    assert main(["smooth", str(logs.jsonl), "--config", str(config), "--out", str(out)]) == 0
    summary = json.loads((out / "smooth.json").read_text())
    assert [s["estimator"] for s in summary["estimators"]] == ["fg-batch", "ekf"]
    assert summary["configs"]["fg-batch"]["prior"]["origin_sigma_m"] == 50.0
    assert summary["configs"]["fg-batch"]["solver"]["mode"] == "batch"  # resolved: the name's own setting
    assert summary["configs"]["ekf"]["gate"]["probability"] == 0.99
    assert summary["configs"]["ekf"]["pair"] == summary["pair"]


@pytest.mark.parametrize(
    ("text", "flags", "match"),
    [
        ("[estimator.ekf.gate]\nprobability = 0.99\n", ["--estimator", "fg-batch"],
         r"sets \[estimator\.ekf\], which --estimator does not run; add --estimator ekf or remove the table"),
        ("[estimator.fg-isam2.solver]\nmode = 'batch'\n", [],
         r"estimator\.fg-isam2\.solver\.mode: set by the estimator's name 'fg-isam2'; remove the key"),
        ("[estimator.ekf]\nwarmup = 3\n", [],
         r"estimator\.ekf: unknown key 'warmup'; allowed keys: adapt_range_noise, drift_walk"),
    ],
)  # fmt: skip
def test_config_file_errors_are_one_line(
    logs: Logs, tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, flags: list[str], match: str
) -> None:
    config = tmp_path / "est.toml"
    config.write_text(text)
    out = tmp_path / "out"
    assert main(["smooth", str(logs.jsonl), "--config", str(config), *flags, "--out", str(out)]) == 1
    assert re.search(match, one_error_line(capsys))
    assert not out.exists()

"""``coopnav smooth`` outputs (issue 13): tracks to the last DR sample, times from the start, the bag, smooth.json.

Measured before: the tracks stopped at the last range (the last 175 s of a
15-minute log missing), the plot's time axis was epoch minutes with a
"+2.08074e7" offset, every estimator wrote a full-rate ``smoothed.bag``, and
``smooth.json`` named neither the inputs' contents nor the gauge.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from tolerances import float_tolerance

from coopnav.cli.main import main
from coopnav.cli.smooth_summary import time_origin
from coopnav.estimators import registry
from coopnav.estimators.inputs import RelativeInputs, drift_variance
from coopnav.estimators.protocol import Pair
from coopnav.io.log import read_log
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.io.screen import record_time
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate
from coopnav.models.drift import DriftPrior
from coopnav.pipeline.replay import replay_log
from coopnav.plots.smooth import smooth_figure
from sim.cli_run import simulate
from sim.scenario import SCENARIOS_DIR, load_scenario

#: The ranges are cut after this time of the 600 s log: the last 300 s have DR only.
RANGES_UNTIL_S = 300.0
#: A Unix time in 2035, for a log stamped as a real one is.
EPOCH_S = 2.08074e9


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("smooth-outputs")
    drift = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=600, seed=11)
    simulate(drift, root / "jsonl", show_progress=False, log_format="jsonl")
    simulate(drift, root / "db3", show_progress=False, log_format="db3")
    full = read_log(root / "jsonl" / "mission.jsonl")
    cut = root / "cut.jsonl"
    with MissionLogWriter(cut, dict(full.metadata)) as writer:
        for rec in full.records:
            if not (isinstance(rec, RangeMeasurement) and rec.t > RANGES_UNTIL_S):
                writer.write(rec)
    return {"jsonl": root / "jsonl" / "mission.jsonl", "db3": root / "db3" / "mission", "cut": cut}


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(["smooth", *argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


# --- tracks to the last DR sample ------------------------------------------------------------------


@pytest.mark.parametrize("name", ["fg-batch", "ekf"])
def test_tracks_run_to_the_last_dr_sample_with_a_growing_covariance(
    name: str, logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = read_log(logs["cut"])
    before = sha256(logs["cut"])
    assert max(r.t for r in log.of_type(RangeMeasurement)) <= RANGES_UNTIL_S
    fv_dr = [r for r in log.of_type(NavSample) if r.vehicle == "fv"]
    assert run(capsys, str(logs["cut"]), "--estimator", name, "--out", str(tmp_path / "out"))[0] == 0
    assert sha256(logs["cut"]) == before
    rows = csv_rows(tmp_path / "out" / name / "trajectories.csv")
    corrections = csv_rows(tmp_path / "out" / name / "corrections.csv")
    t = np.array([float(r["t"]) for r in rows])
    assert t[-1] == fv_dr[-1].t == 600.0  # not the last range's time
    assert len(rows) == len(fv_dr)
    np.testing.assert_array_equal([float(r["t_rel_s"]) for r in rows], t - record_time(log.records[0]))

    # After the last range: the LV's DR plus the last correction, its covariance the last
    # range's plus what the drift prior allows over both vehicles' DR displacements since.
    last = corrections[-1]
    t_last = float(last["t"])
    assert t_last <= RANGES_UNTIL_S
    view = RelativeInputs(Pair())
    for rec in log.records:
        view.add(rec)
    after = np.flatnonzero(t > t_last)
    assert after.size >= (600.0 - RANGES_UNTIL_S)  # every 1 s DR sample after the last range
    prior = DriftPrior()  # both estimators run on the default prior
    for k in after:
        grown = sum(
            drift_variance(prior, math.dist(*((p.north, p.east) for p in (track.at(t[k]), track.at(t_last)))))
            for track in (view.lv, view.fv)
        )
        want = float(last["cov_nn"]) + grown
        assert float(rows[k]["cov_nn"]) == pytest.approx(want, abs=float_tolerance(want, 16))
        assert float(rows[k]["cov_ee"]) >= float(last["cov_ee"])
        lv_dr = view.lv.at(t[k])
        held = float(rows[k]["lv_north_m"]) - lv_dr.north
        # lv_north = DR + offset rounds at the larger of the two, and the subtraction again.
        scale = max(abs(lv_dr.north), abs(float(last["offset_north_m"])))
        assert held == pytest.approx(float(last["offset_north_m"]), abs=float_tolerance(scale, 4))
    assert float(rows[-1]["cov_nn"]) > 4.0 * float(last["cov_nn"])  # measured x40: it grows, not stays


# --- time axes -------------------------------------------------------------------------------------


def shifted(records: tuple[Message, ...], by: float) -> list[Message]:
    stamps = ("t", "t_sent", "t_received")
    return [dataclasses.replace(r, **{f: getattr(r, f) + by for f in stamps if hasattr(r, f)}) for r in records]


def test_the_plot_time_axis_is_seconds_from_the_log_start(logs: dict[str, Path]) -> None:
    records = shifted(read_log(logs["jsonl"]).records, EPOCH_S)
    result = replay_log(records, "closed-form", Pair())
    fig = smooth_figure([result], EPOCH_S)
    left = fig.axes[0]
    (line,) = left.get_lines()
    x = np.asarray(line.get_xdata(), dtype=float)
    assert result.correction is not None
    np.testing.assert_allclose(x, result.correction.t - EPOCH_S, atol=float_tolerance(EPOCH_S, 2))
    assert x[0] > 0.0
    assert x[-1] <= 600.0
    assert left.get_xlabel() == f"time from the log's start (s; t = 0 at stamp {EPOCH_S:.3f} s)"
    fig.canvas.draw()
    assert left.xaxis.get_major_formatter().get_offset() == ""  # no "+2.08074e9" beside the ticks


# --- the bag ---------------------------------------------------------------------------------------


def test_bag_none_writes_no_bag(logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert run(capsys, str(logs["jsonl"]), "--estimator", "closed-form", "--bag", "none", "--out", str(out))[0] == 0
    assert sorted(p.name for p in (out / "closed-form").iterdir()) == ["corrections.csv", "trajectories.csv"]
    assert json.loads((out / "smooth.json").read_text())["bag"] == {"mode": "none"}


def test_the_compact_bag_holds_only_the_tracks_at_the_rate(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, rate = tmp_path / "out", 0.2
    assert run(capsys, str(logs["jsonl"]), "--estimator", "ekf", "--bag-rate", str(rate), "--out", str(out))[0] == 0
    bag = read_log(out / "ekf" / "smoothed.bag")
    assert (bag.metadata["bag"], bag.metadata["rate_hz"]) == ("compact", rate)
    assert {type(r) for r in bag.records} == {NavSample}  # no estimates, ranges or truth
    rows = csv_rows(out / "ekf" / "trajectories.csv")
    row_t = np.array([float(r["t"]) for r in rows])
    for vehicle, prefix in (("lv", "lv"), ("fv", "fv")):
        navs = [r for r in bag.of_type(NavSample) if r.vehicle == vehicle]
        t = np.array([r.t for r in navs])
        # One sample every 1/rate s of the 600 s of 1 s DR, from the first; the last DR sample ends it.
        np.testing.assert_allclose(t, np.arange(0.0, 600.0 + 1.0, 1.0 / rate), atol=float_tolerance(600.0, 2))
        for r in navs:
            row = rows[int(np.argmin(np.abs(row_t - r.t)))]  # the bag's stamps are whole nanoseconds
            assert r.north == pytest.approx(float(row[f"{prefix}_north_m"]), abs=float_tolerance(1e3, 4))
    assert json.loads((out / "smooth.json").read_text())["bag"] == {"mode": "compact", "rate_hz": rate}


def test_bag_rate_with_another_bag_is_a_one_line_error(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code, err = run(capsys, str(logs["jsonl"]), "--bag", "full", "--bag-rate", "2", "--out", str(out))
    assert code == 1
    assert err.strip() == ("coopnav smooth: error: --bag-rate 2 applies to --bag compact only (not --bag full); "
                           "remove --bag-rate or give --bag compact")  # fmt: skip
    assert not out.exists()


@pytest.mark.parametrize(("value", "message"), [
    ("0", "--bag-rate"), ("nan", "--bag-rate"), ("1e9", "faster than any navigation sensor logs"),
    ("fast", "--bag-rate='fast' must be a number of Hz > 0"),
])  # fmt: skip
def test_a_bad_bag_rate_is_a_usage_error(
    value: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["smooth", str(tmp_path / "x.jsonl"), "--bag-rate", value, "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err.splitlines()[-1]
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


# --- smooth.json -----------------------------------------------------------------------------------


def test_smooth_json_records_the_inputs_config_time_gauge_and_score(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "est.toml"
    config.write_text("[estimator.ekf.gate]\nprobability = 0.99\n")
    out = tmp_path / "out"
    argv = [str(logs["cut"]), "--config", str(config), "--estimator", "ekf", "--estimator", "closed-form"]
    assert run(capsys, *argv, "--out", str(out))[0] == 0
    summary = json.loads((out / "smooth.json").read_text())
    assert summary["inputs"] == {
        "log": {"path": str(logs["cut"]), "sha256": {"cut.jsonl": sha256(logs["cut"])}},
        "config": {"path": str(config), "sha256": {"est.toml": sha256(config)}},
        "topics": None,
        "truth_files": {},
    }
    # The resolved config as it ran: every field of the estimator's config class.
    resolved = registry.spec("ekf").resolve(Pair(), None)
    assert set(summary["configs"]["ekf"]) == {f.name for f in dataclasses.fields(resolved)}
    assert summary["configs"]["ekf"]["gate"]["probability"] == 0.99

    log = read_log(logs["cut"])
    assert summary["time"]["t0_stamp_s"] == record_time(log.records[0])
    assert summary["time"]["t0_utc"].startswith("1970-01-01T00:00:00")  # a simulated log starts at stamp 0
    assert summary["time"]["tracks_end_stamp_s"] == summary["time"]["log_end_stamp_s"] == 600.0
    assert summary["time"]["last_range_stamp_s"] <= RANGES_UNTIL_S
    assert summary["gauge"]["vehicle"] == "fv"
    assert summary["gauge"]["frame"] == "the DR frame of 'fv'"
    first_fv = next(r for r in log.of_type(NavSample) if r.vehicle == "fv")
    assert summary["gauge"]["origin"] == {"t": first_fv.t, "north_m": first_fv.north, "east_m": first_fv.east}

    score = summary["score"]
    assert score["vehicles_with_truth"] == ["fv", "lv"]
    for name in ("ekf", "closed-form"):
        used = score["estimators"][name]
        corrections = csv_rows(out / name / "corrections.csv")
        assert used["correction"] == {"scored": len(corrections), "unscored": 0}
        assert used["track"]["scored"] + used["track"]["unscored"] == len(csv_rows(out / name / "trajectories.csv"))
        assert used["prior_estimates"] == sum(r["status"] == "prior" for r in corrections)


def test_a_ros2_bag_directory_is_hashed_file_by_file(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = logs["db3"]
    out = tmp_path / "out"
    assert run(capsys, str(bag), "--estimator", "closed-form", "--bag", "none", "--out", str(out))[0] == 0
    got = json.loads((out / "smooth.json").read_text())["inputs"]["log"]
    files = sorted(p for p in bag.rglob("*") if p.is_file())
    assert len(files) >= 2  # metadata.yaml and the storage file
    assert got == {"path": str(bag), "sha256": {p.relative_to(bag).as_posix(): sha256(p) for p in files}}


def test_full_bag_still_has_every_sample_and_the_estimates(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert run(capsys, str(logs["cut"]), "--estimator", "closed-form", "--bag", "full", "--out", str(out))[0] == 0
    bag = read_log(out / "closed-form" / "smoothed.bag")
    rows = csv_rows(out / "closed-form" / "trajectories.csv")
    assert len(bag.of_type(NavSample)) == 2 * len(rows)
    assert len(bag.of_type(RelativeEstimate)) == len(csv_rows(out / "closed-form" / "corrections.csv"))
    assert max(r.t for r in bag.of_type(NavSample)) == float(rows[-1]["t"]) == 600.0


def test_the_time_origin_reads_an_epoch_stamp_as_a_date() -> None:
    assert time_origin(EPOCH_S)["t0_utc"] == "2035-12-08T15:20:00+00:00"
    assert time_origin(1e300)["t0_utc"] is None  # a valid float stamp, but no date

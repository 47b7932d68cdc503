"""``coopnav sim``: outputs, overrides and one-line errors for bad scenarios."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from coopnav.cli.main import main
from coopnav.io.log import read_log
from coopnav.messages import GroundTruth


def test_sim_writes_a_bag_reports_and_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main(["sim", "thesis-correction", "--out", str(out), "--duration", "120", "--seed", "3"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["mission.bag", "report_fv.csv", "report_lv.csv", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 3
    assert summary["sim_seconds"] == 120.0
    log = read_log(out / "mission.bag")
    assert max(r.t for r in log.of_type(GroundTruth)) == pytest.approx(120.0)
    assert log.metadata["scenario"]["simulation"]["seed"] == 3
    assert len(log.records) == summary["records"]
    rows = list(csv.DictReader((out / "report_lv.csv").open()))
    assert len(rows) == 121  # t = 0..120 s at the 1 s log period
    assert set(rows[0]) >= {"t_s", "north_m", "east_m", "course_deg", "waypoint_north_m", "status", "comms"}
    assert capsys.readouterr().out.rstrip().endswith(f"wrote {out / 'mission.bag'}")


@pytest.mark.parametrize(("fmt", "log_name"), [("db3", "mission"), ("mcap", "mission"), ("jsonl", "mission.jsonl")])
def test_every_log_format_holds_the_same_records(
    fmt: str, log_name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["sim", "thesis-correction", "--duration", "30", "--seed", "4"]
    assert main([*args, "--out", str(tmp_path / "bag")]) == 0
    assert main([*args, "--out", str(tmp_path / fmt), "--format", fmt]) == 0
    assert capsys.readouterr().out.rstrip().endswith(f"wrote {tmp_path / fmt / log_name}")
    names = sorted(p.name for p in (tmp_path / fmt).iterdir())
    assert names == [log_name, "report_fv.csv", "report_lv.csv", "summary.json"]
    bag, other = read_log(tmp_path / "bag" / "mission.bag"), read_log(tmp_path / fmt / log_name)
    assert [type(r) for r in other.records] == [type(r) for r in bag.records]
    assert other.metadata == bag.metadata
    if fmt != "jsonl":
        assert other.records == bag.records  # the bag formats store the same values


@pytest.mark.parametrize("fmt", ["bag", "jsonl"])
def test_sim_replaces_an_output_only_with_overwrite(
    fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    args = ["sim", "thesis-raster", "--out", str(out), "--duration", "5", "--format", fmt]
    assert main(args) == 0
    log = out / f"mission.{fmt}"
    before = log.read_bytes()
    capsys.readouterr()
    assert main([*args, "--seed", "9"]) == 1
    err = capsys.readouterr().err.strip()
    expected = "exists and is not empty; choose a new directory or pass --overwrite to replace it"
    assert err == f"coopnav sim: error: --out {out} {expected}"
    assert log.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == [log.name, "report_fv.csv", "report_lv.csv", "summary.json"]
    assert main([*args, "--seed", "9", "--overwrite"]) == 0
    assert log.read_bytes() != before
    assert json.loads((out / "summary.json").read_text())["seed"] == 9
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_unknown_format_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["sim", "thesis-raster", "--out", str(tmp_path), "--format", "csv"])
    assert exc.value.code == 2
    assert "--format: invalid choice: 'csv'" in capsys.readouterr().err


def _bad(tmp_path: Path, text: str, capsys: pytest.CaptureFixture[str]) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["sim", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    return err[0]


GOOD = """
[[vehicle]]
name = "lv"
role = "leader"
[vehicle.leader]
mission = "thesis-raster"
"""


def test_unknown_key_names_it_and_the_allowed_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _bad(tmp_path, GOOD + "[vehicle.dynamics]\nmax_sped_mps = 2.0\n", capsys)
    assert "vehicle[0].dynamics: unknown key 'max_sped_mps'" in line
    assert "max_speed_mps" in line


def test_bad_value_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _bad(tmp_path, GOOD + "[vehicle.nav_error]\ncompass_bias_deg = 200.0\n", capsys)
    assert "vehicle[0].nav_error: compass_bias_deg=200.0" in line


def test_bad_type_names_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _bad(tmp_path, '[simulation]\nduration_s = "long"\n' + GOOD, capsys)
    assert "simulation.duration_s='long' must be a number" in line


def test_missing_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sim", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")])
    assert code == 1
    assert "cannot read" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("flag", "value"), [("--seed", "-1"), ("--seed", "x"), ("--duration", "0"), ("--duration", "nan")]
)
def test_bad_flags_exit_2_naming_the_flag(
    flag: str, value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["sim", "thesis-raster", "--out", str(tmp_path), flag, value])
    assert exc.value.code == 2
    assert flag in capsys.readouterr().err

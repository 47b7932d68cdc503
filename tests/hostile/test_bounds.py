"""Hostile values: every bound is one check (coopnav.limits) that CLI flags, TOML scenarios and the API share.

Each case is a reproduction from issue 14: a value that used to overflow into a
traceback, run for years, or exit 0 with a table of NaN now fails at once with
one line naming the value, the limit and the fix.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from coopnav import limits
from coopnav.cli.main import main
from coopnav.errors import ConfigError
from sim.missions import Mission, Waypoint, raster
from sim.scenario import RasterConfig, SimulationConfig, load_scenario
from sim.study.config import StudyConfig
from sim.tp_follower import TestPointConfig

SCENARIO = """
name = "hostile"
[simulation]
{simulation}
[[vehicle]]
name = "lv"
role = "leader"
[vehicle.leader]
mission = "raster"
[vehicle.leader.raster]
{raster}
{tables}
"""


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """The exit code and stderr of ``coopnav ARGV`` (argparse's usage errors exit through SystemExit)."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def scenario_file(tmp_path: Path, simulation: str = "", raster_keys: str = "", tables: str = "") -> Path:
    path = tmp_path / "hostile.toml"
    path.write_text(SCENARIO.format(simulation=simulation, raster=raster_keys, tables=tables))
    return path


# --- coopnav sim ---------------------------------------------------------------------------------


@pytest.mark.parametrize("duration", ["1e308", "1e9", "2592001"])
def test_sim_duration_above_the_limit(duration: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code, err = run_cli(["sim", "thesis-raster", "--out", str(out), "--duration", duration], capsys)
    assert code == 2
    line = one_line(err)
    assert "--duration=" in line
    assert "above the limit of 2.592e+06 s (30 days" in line
    assert not out.exists()


@pytest.mark.parametrize("duration", ["inf", "nan", "--duration=-inf"])
def test_sim_duration_not_finite(duration: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    flag = [duration] if duration.startswith("--") else ["--duration", duration]
    code, err = run_cli(["sim", "thesis-raster", "--out", str(tmp_path / "o"), *flag], capsys)
    assert code == 2
    assert "is not a finite number" in one_line(err)


def test_scenario_duration_above_the_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = scenario_file(tmp_path, simulation="duration_s = 1e44")
    with pytest.raises(ConfigError, match=r"^hostile\.toml\.simulation: duration_s=1e\+44 s is above the limit"):
        load_scenario(path)
    code, err = run_cli(["sim", str(path), "--out", str(tmp_path / "out")], capsys)
    assert code == 1
    assert "duration_s=1e+44 s is above the limit of 2.592e+06 s" in one_line(err)
    assert not (tmp_path / "out").exists()


def test_scenario_steps_above_the_limit() -> None:
    # 30 days is allowed at the default step, not at a 1 ms one (2.6e9 steps).
    assert SimulationConfig(duration_s=limits.DURATION_S.value).duration_s == limits.DURATION_S.value
    with pytest.raises(ConfigError, match=r"is 2\.59e\+09 steps, above the limit of 2\.592e\+07 .*longer dt_s"):
        SimulationConfig(duration_s=limits.DURATION_S.value, dt_s=1e-3, control_period_s=1.0, log_period_s=1.0)


def test_scenario_raster_lines_above_the_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # 1e8 lines allocated 1.1 GB before simulating anything; now the table is refused at load.
    path = scenario_file(tmp_path, raster_keys="n_lines = 100000000")
    expected = r"vehicle\[0\]\.leader\.raster: n_lines=100000000 is above the limit of 50000"
    with pytest.raises(ConfigError, match=expected):
        load_scenario(path)
    code, err = run_cli(["sim", str(path), "--out", str(tmp_path / "out")], capsys)
    assert code == 1
    assert "n_lines=100000000 is above the limit of 50000" in one_line(err)


@pytest.mark.parametrize(
    ("simulation", "tables", "message"),
    [
        ("control_period_s = 1e308", "", "simulation: control_period_s=1e+308 s is above the limit of 2.592e+06 s"),
        ("log_period_s = 1e308", "", "simulation: log_period_s=1e+308 s is above the limit"),
        ("", "[vehicle.dynamics]\ndepth_m = 1e308", "dynamics: depth_m=1e+308 m is above the limit of 11000 m"),
        ("", "[vehicle.dynamics]\nmax_speed_mps = 1e308", "max_speed_mps=1e+308 m/s is above the limit of 25 m/s"),
        ("", "[vehicle.nav_error]\nspeed_noise_mps = 1e308", "speed_noise_mps=1e+308 m/s is above the limit"),
        ("", "[vehicle.nav_error]\nspeed_scale_error = 1e308", "speed_scale_error=1e+308 is above the limit of 1"),
        ("", "[modem]\nping_duration_s = 1e308", "modem: ping_duration_s=1e+308 s is above the limit of 2.592e+06 s"),
        ("", "[modem]\nrange_sigma_m = 1e308", "modem: range_sigma_m=1e+308 m is above the limit of 4.0075e+07 m"),
        ("", "", ""),  # the same file with none of them runs
    ],
)
def test_scenario_values_that_overflowed_the_simulation(
    simulation: str, tables: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Found by setting every number of a bundled scenario to 1e308: these raised OverflowError
    # mid-run (acoustics, the step count) or stopped the run on a NaN position record.
    path = scenario_file(tmp_path, simulation=simulation + "\nduration_s = 2.0", tables=tables)
    out = tmp_path / "out"
    code, err = run_cli(["sim", str(path), "--out", str(out)], capsys)
    if not message:
        assert code == 0
        return
    assert code == 1
    assert message in one_line(err)
    assert not out.exists()


def test_test_point_radius_above_the_limit() -> None:
    with pytest.raises(ConfigError, match=r"^tp_radius_m=1e\+308 m is above the limit of 4\.0075e\+07 m"):
        TestPointConfig(tp_radius_m=1e308)


def test_raster_limits_through_the_api() -> None:
    with pytest.raises(ConfigError, match=r"^n_lines=100000000 is above the limit of 50000"):
        RasterConfig(n_lines=100_000_000)
    with pytest.raises(ConfigError, match=r"^n_lines=10000000000 is above the limit"):
        raster(line_length_m=200.0, line_spacing_m=20.0, n_lines=10**10, depth_m=5.0, speed_mps=1.5)
    with pytest.raises(ConfigError, match=r"^line_spacing_m=1e\+300 m is above the limit of 4\.0075e\+07 m"):
        RasterConfig(line_spacing_m=1e300)
    with pytest.raises(ConfigError, match=r"n_lines=2\.5 must be an integer"):
        RasterConfig(n_lines=2.5)  # type: ignore[arg-type]


def test_mission_waypoints_above_the_limit() -> None:
    wp = Waypoint(0.0, 0.0, 5.0, 1.5)
    many = int(limits.MISSION_WAYPOINTS.value) + 1
    with pytest.raises(ConfigError, match=rf"the mission has {many} waypoints, above the limit of 100000"):
        Mission("huge", (wp,) * many)


# --- coopnav study -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["range-errors", "--iterations", str(10**30), "--values", "1"],
            "--iterations=1e+30 is above the limit of 2e+06",
        ),
        (["single-run", "--corrections", "1000000000"], "--corrections=1000000000 is above the limit of 1000"),
        (["single-run", "--speed", "1e308"], "--speed=1e+308 m/s is above the limit of 25 m/s"),
        (["single-run", "--transit-time", "1e308"], "--transit-time=1e+308 s is above the limit of 2.592e+06 s"),
        (["single-run", "--dr-time", "inf"], "--dr-time=inf s is not a finite number"),
        (["single-run", "--delay", "1e300"], "--delay=1e+300 s is above the limit"),
        (["single-run", "--max-spurious-m", "1e300"], "--max-spurious-m=1e+300 m is above the limit of 4.0075e+07 m"),
        (["single-run", "--forced-error=1e308,0"], "--forced-error=1e+308 m is beyond the limit of \u00b14.0075e+07 m"),
        (["single-run", "--tps=1e308,0;0,0"], "TP1 north=1e+308 m is beyond the limit"),
    ],
)
def test_study_flag_above_the_limit(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, err = run_cli(["study", *args], capsys)
    assert code == 2
    line = one_line(err)
    assert message in line, line
    assert "give a smaller" in line or "finite" in line


@pytest.mark.parametrize(
    ("sweep", "values", "message"),
    [
        ("baseline-length", "1e308", "baseline length=1e+308 m is above the limit"),
        ("transit-time", "1e308", "transit_time_s=1e+308 s is above the limit"),
        ("range-errors", "inf", "max ranging error=inf m is not a finite number"),
    ],
)
def test_study_swept_value_above_the_limit(
    sweep: str, values: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = run_cli(["study", sweep, "--values", values], capsys)
    assert code == 1
    assert message in one_line(err)


def test_study_iterations_times_corrections_above_the_limit(capsys: pytest.CaptureFixture[str]) -> None:
    # Each is in range alone; their product (x 49 bias pairs x 2 TPs) is 9.8e6 ranges.
    code, err = run_cli(["study", "range-errors", "--iterations", "100000", "--values", "1"], capsys)
    assert code == 1
    expected = "iterations=100000 x corrections=1 x 49 bias pairs x 2 TPs is 9800000 ranges, above the limit of 2e+06"
    assert expected in one_line(err)
    with pytest.raises(ConfigError, match=r"x 1 bias pairs x 2 TPs is 2000000000 ranges, above the limit"):
        StudyConfig(lv_bias_deg=0.0, fv_bias_deg=0.0, iterations=1_000_000, corrections=1000)


def test_study_sweep_values_above_the_limit(capsys: pytest.CaptureFixture[str]) -> None:
    values = ",".join(str(v) for v in range(101))
    code, err = run_cli(["study", "transit-time", "--values", values], capsys)
    assert code == 1
    assert "the number of --values=101 is above the limit of 100" in one_line(err)


def test_study_at_the_limits_is_finite(capsys: pytest.CaptureFixture[str]) -> None:
    # The largest values allowed give numbers, not NaN (1e308 m/s used to exit 0 with a table of NaN).
    days30 = str(limits.DURATION_S.value)
    argv = ["study", "single-run", "--speed", "25", "--dr-time", days30, "--transit-time", days30, "--format", "json"]
    code, _ = run_cli(argv, capsys)
    assert code == 0
    cfg = StudyConfig(speed_mps=25.0, dr_time_s=limits.DURATION_S.value, transit_time_s=limits.DURATION_S.value)
    assert all(math.isfinite(t) for t in cfg.transit_times_s())


def test_study_api_names_the_field() -> None:
    with pytest.raises(ConfigError, match=r"^speed_mps=1e\+308 m/s is above the limit of 25 m/s \(about 50 knots"):
        StudyConfig(speed_mps=1e308)
    with pytest.raises(ConfigError, match=r"^iterations=1e\+30 is above the limit of 2e\+06"):
        StudyConfig(iterations=10**30)


# --- coopnav smooth --lv / --fv ------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "run"
    assert main(["sim", "thesis-correction", "--out", str(out), "--duration", "10", "--format", "jsonl"]) == 0
    return out / "mission.jsonl"


@pytest.mark.parametrize("flag", ["--lv", "--fv"])
def test_smooth_unknown_vehicle_is_named(
    flag: str, sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = sim_log.read_bytes()
    out = tmp_path / "smooth"
    code, err = run_cli(["smooth", str(sim_log), flag, "zz", "--out", str(out)], capsys)
    assert code == 1
    line = one_line(err)
    assert f"{flag} 'zz' is not a vehicle in the log" in line
    assert "fv, lv" in line  # the vehicles found
    assert "give --fv NAME" not in line
    assert not out.exists()
    assert sim_log.read_bytes() == before


# --- integers beyond any float ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("simulation", "raster_keys", "message"),
    [
        (f"duration_s = {10**400}", "", r"simulation\.duration_s is an integer of 1329 bits, beyond any float"),
        ("", f"n_lines = {10**400}", r"n_lines=\(an integer of 1329 bits\) is above the limit of 50000"),
    ],
)
def test_toml_integers_beyond_any_float(
    simulation: str, raster_keys: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # tomllib reads integers of any size; float() of one raised OverflowError.
    path = scenario_file(tmp_path, simulation=simulation, raster_keys=raster_keys)
    with pytest.raises(ConfigError, match=message):
        load_scenario(path)
    code, err = run_cli(["sim", str(path), "--out", str(tmp_path / "out")], capsys)
    assert code == 1
    assert one_line(err).startswith("coopnav sim: error: hostile.toml")

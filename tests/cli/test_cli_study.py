"""``coopnav study SWEEP`` run in-process through the ``coopnav`` dispatcher."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import pytest

from coopnav import __version__
from coopnav.cli.main import EXIT_ERROR, EXIT_USAGE, main

SUMMARY_KEYS = {"x", "pre_error_mean_m", "residual_mean_m", "residual_p95_m", "residual_max_m", "n_runs"}
THREE_TPS = "-200,100;-200,-100;-300,0"
AUTO_RUNS = 49  # 7 LV x 7 FV automatic compass biases


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run ``coopnav ARGV`` and return the exit code, stdout and stderr."""
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def run_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> Any:
    """Run ``coopnav ARGV --format json``, require success, and return the parsed output."""
    code, out, err = run_cli([*argv, "--format", "json"], capsys)
    assert code == 0, err
    return json.loads(out)


def usage_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``coopnav ARGV``, require an argparse usage error, and return its one stderr line."""
    with pytest.raises(SystemExit) as exc_info:
        main(argv)
    assert exc_info.value.code == EXIT_USAGE
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def handler_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``coopnav ARGV``, require a handler error (exit 1), and return its one stderr line."""
    code, _, err = run_cli(argv, capsys)
    assert code == EXIT_ERROR
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("coopnav study: error: ")
    return lines[0]


# --- the top-level dispatcher ------------------------------------------------------------------


def test_no_command_prints_help_and_returns_usage_code(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli([], capsys)
    assert code == EXIT_USAGE
    assert out == ""
    assert "usage: coopnav" in err


def test_version_exits_zero(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc_info:
        main(["--version"])
    assert exc_info.value.code in (0, None)
    assert __version__ in capsys.readouterr().out


def test_study_without_sweep_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    line = usage_error(["study"], capsys)
    assert "SWEEP" in line


def test_unknown_sweep_is_a_usage_error_naming_it(capsys: pytest.CaptureFixture[str]) -> None:
    line = usage_error(["study", "no-such-sweep"], capsys)
    assert line.startswith("coopnav study: error: ")
    assert "no-such-sweep" in line
    assert "transit-time" in line  # lists the choices


def test_global_flags_before_the_command_are_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["-q", "study", "single-run", "--format", "json"], capsys)
    assert code == 0
    assert json.loads(out)["residual_m"] > 0.0


# --- single-run ----------------------------------------------------------------------------------


def test_single_run_json_is_one_object_with_the_thesis_settings(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "single-run"], capsys)
    assert isinstance(data, dict)
    assert data["lv_bias_deg"] == -3.0
    assert data["fv_bias_deg"] == 3.0
    assert data["heading_deg"] == 90.0
    assert data["pre_error_m"] > data["residual_m"] >= 0.0
    assert data["correction"] == 1
    assert "rounds" not in data


def test_single_run_options_override_its_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "single-run", "--heading-deg", "45", "--lv-bias-deg", "-1", "--fv-bias-deg", "2"], capsys)
    assert (data["heading_deg"], data["lv_bias_deg"], data["fv_bias_deg"]) == (45.0, -1.0, 2.0)


def test_single_run_with_several_corrections_lists_every_round(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "single-run", "--corrections", "3"], capsys)
    assert [r["correction"] for r in data["rounds"]] == [1, 2, 3]
    assert data["correction"] == 3
    assert data["residual_m"] == data["rounds"][-1]["residual_m"]


def test_single_run_csv_and_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["study", "single-run", "--format", "csv"], capsys)
    assert code == 0
    rows = list(csv.DictReader(io.StringIO(out)))
    assert len(rows) == 1
    assert float(rows[0]["lv_bias_deg"]) == -3.0
    code, out, _ = run_cli(["study", "single-run"], capsys)
    assert code == 0
    header, *body = out.strip().splitlines()
    assert "pre_error_m" in header.split()
    assert len(body) == 1


# --- sweeps: output formats ----------------------------------------------------------------------


def test_transit_time_json_is_a_list_of_summaries(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "transit-time", "--values", "0,500"], capsys)
    assert isinstance(data, list)
    assert len(data) == 2
    for point in data:
        assert set(point) >= SUMMARY_KEYS
        assert point["n_runs"] == AUTO_RUNS
        assert point["residual_max_m"] >= point["residual_p95_m"] >= 0.0
    assert [p["x"] for p in data] == [0.0, 500.0]
    assert data[1]["residual_mean_m"] > data[0]["residual_mean_m"]


def test_transit_time_csv_matches_json_exactly(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "transit-time", "--values", "0,500"], capsys)
    code, out, _ = run_cli(["study", "transit-time", "--values", "0,500", "--format", "csv"], capsys)
    assert code == 0
    lines = out.strip().splitlines()
    assert len(lines) == 3  # header + one line per value
    assert lines[0].split(",")[0] == "x"
    rows = list(csv.DictReader(io.StringIO(out)))
    assert set(rows[0]) == set(data[0])
    for row, point in zip(rows, data, strict=True):
        for key, value in point.items():
            assert float(row[key]) == value, key


def test_transit_time_table_has_a_header_and_a_line_per_value(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["study", "transit-time", "--values", "0,250,500"], capsys)
    assert code == 0
    header, *body = out.rstrip("\n").splitlines()
    assert set(header.split()) >= SUMMARY_KEYS
    assert len(body) == 3
    assert {len(line) for line in [header, *body]} == {len(header)}  # aligned


@pytest.mark.parametrize(
    ("argv", "plot_name"),
    [
        (["study", "single-run"], "single.png"),
        (["study", "transit-time", "--values", "0,500"], "sweep.png"),
    ],
)
def test_plot_writes_a_png(argv: list[str], plot_name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "figs" / plot_name
    code, out, _ = run_cli([*argv, "--plot", str(target)], capsys)
    assert code == 0
    assert out  # the numbers are printed as well
    assert target.read_bytes().startswith(b"\x89PNG")
    assert [p.name for p in target.parent.iterdir()] == [plot_name]  # no temp file left


# --- sweeps: settings ----------------------------------------------------------------------------


def test_explicit_auto_bias_overrides_and_fixed_bias_gives_seven_runs(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "transit-time", "--values", "0", "--lv-bias-deg", "auto", "--fv-bias-deg", "3"], capsys)
    assert [p["n_runs"] for p in data] == [7]


def test_iterations_multiply_the_runs(capsys: pytest.CaptureFixture[str]) -> None:
    one = run_json(["study", "transit-time", "--values", "0"], capsys)
    two = run_json(["study", "transit-time", "--values", "0", "--iterations", "2"], capsys)
    assert two[0]["n_runs"] == 2 * one[0]["n_runs"] == 2 * AUTO_RUNS
    fixed = ["study", "transit-time", "--values", "0", "--lv-bias-deg", "auto", "--fv-bias-deg", "3"]
    assert run_json([*fixed, "--iterations", "2"], capsys)[0]["n_runs"] == 14


def test_three_tps_run_the_multi_point_correction(capsys: pytest.CaptureFixture[str]) -> None:
    data = run_json(["study", "transit-time", "--values", "0,500", f"--tps={THREE_TPS}"], capsys)
    assert len(data) == 2
    assert data[0]["x"] == 0.0
    assert math.isfinite(data[0]["residual_mean_m"])
    assert math.isfinite(data[0]["residual_max_m"])
    two_tp = run_json(["study", "transit-time", "--values", "0"], capsys)
    assert data[0]["residual_mean_m"] != two_tp[0]["residual_mean_m"]  # the layout was used


@pytest.mark.parametrize(
    "argv",
    [
        ["study", "transit-time", "--values", "0", "--tps", THREE_TPS],
        ["study", "transit-time", "--values", "0", "--tps", "-200,100;-200,-100"],
        ["study", "single-run", "--forced-error", "-10,5"],
    ],
    ids=["tps-three", "tps-two", "forced-error"],
)
def test_point_options_accept_a_leading_minus_as_a_separate_argument(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    # The thesis's TPs are behind the LV, so their north is negative: `--tps -200,100;...`
    # is the ordinary spelling (the --help text and the Fig. 46 default are like this).
    code, out, err = run_cli([*argv, "--format", "json"], capsys)
    assert code == 0, err
    assert json.loads(out)


def test_baseline_length_rejects_three_tps_given_as_a_separate_argument(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "baseline-length", "--tps", "-200,100;-200,-100;-100,0"], capsys)
    assert "3 TPs" in line


def test_the_swept_option_itself_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "range-errors", "--values", "10", "--max-spurious-m", "10"], capsys)
    assert "--max-spurious-m is what the range-errors sweep varies; give its values with --values" in line
    line = handler_error(["study", "transit-time", "--transit-time", "100"], capsys)
    assert "--transit-time is what the transit-time sweep varies" in line


def test_same_seed_gives_identical_output(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["study", "range-errors", "--values", "10", "--iterations", "3", "--p-spurious", "0.4"]
    argv += ["--seed", "7"]
    code_a, out_a, _ = run_cli([*argv, "--format", "json"], capsys)
    code_b, out_b, _ = run_cli([*argv, "--format", "json"], capsys)
    assert code_a == code_b == 0
    assert out_a == out_b


def test_different_seeds_with_spurious_ranges_differ(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["study", "range-errors", "--values", "10", "--iterations", "3", "--p-spurious", "0.4"]
    a = run_json([*argv, "--seed", "1"], capsys)
    b = run_json([*argv, "--seed", "2"], capsys)
    assert a[0]["n_runs"] == b[0]["n_runs"] == 3 * AUTO_RUNS
    assert a[0]["residual_mean_m"] != b[0]["residual_mean_m"]


def test_a_values_numbers_do_not_depend_on_the_other_values_swept(capsys: pytest.CaptureFixture[str]) -> None:
    # Each swept value draws from a generator seeded by the seed and the value itself.
    argv = ["study", "range-errors", "--iterations", "3", "--p-spurious", "0.4", "--seed", "5"]
    alone = run_json([*argv, "--values", "10"], capsys)
    swept = run_json([*argv, "--values", "0,10"], capsys)
    assert swept[1]["x"] == alone[0]["x"] == 10.0
    assert swept[1] == alone[0]


# --- bad input: usage errors (exit 2, one line naming the option) -------------------------------


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--speed", "-1"),
        ("--speed", "abc"),
        ("--speed", "nan"),
        ("--speed", "0"),
        ("--heading-deg", "400"),
        ("--lv-bias-deg", "200"),
        ("--lv-bias-deg", "sometimes"),
        ("--fv-bias-deg", "-181"),
        ("--p-spurious", "1.5"),
        ("--p-spurious", "-0.1"),
        ("--max-spurious-m", "-1"),
        ("--iterations", "0"),
        ("--iterations", "1.5"),
        ("--tps", "1,2"),
        ("--tps", "a,b;c,d"),
        ("--tps", "1,2,3,4;5,6"),
        ("--tps", "1,2;nan,3"),
        ("--forced-error", "1"),
        ("--forced-error", "1,2,3"),
        ("--forced-error", "nan,0"),
        ("--dr-time", "-5"),
        ("--transit-time", "-1"),
        ("--delay", "-1"),
        ("--corrections", "0"),
        ("--seed", "-1"),
        ("--values", "a,b"),
        ("--repeat-model", "sometimes"),
        ("--format", "xml"),
    ],
)
def test_bad_option_is_a_one_line_usage_error_naming_it(
    option: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    line = usage_error(["study", "transit-time", "--values", "0", f"{option}={value}"], capsys)
    assert line.startswith("coopnav study: error: ")
    assert option in line
    assert "Traceback" not in line


@pytest.mark.parametrize(
    ("option", "value"),
    [("--speed", "-1"), ("--heading-deg", "400"), ("--fv-bias-deg", "-181"), ("--dr-time", "-5"), ("--seed", "-1")],
)
def test_negative_numbers_as_separate_arguments_are_checked(
    option: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    line = usage_error(["study", "single-run", option, value], capsys)
    assert f"{option}=" in line
    assert value in line


def test_usage_error_does_not_repeat_the_option_name(capsys: pytest.CaptureFixture[str]) -> None:
    line = usage_error(["study", "single-run", "--speed", "-1"], capsys)
    assert "argument --speed" not in line
    assert line.count("--speed") == 1


# --- bad input: handler errors (exit 1, one line) ------------------------------------------------


def test_single_run_rejects_auto_bias(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "single-run", "--lv-bias-deg", "auto"], capsys)
    assert "--lv-bias-deg" in line


def test_single_run_rejects_iterations(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "single-run", "--iterations", "2"], capsys)
    assert "--iterations" in line


def test_single_run_rejects_values(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "single-run", "--values", "1,2"], capsys)
    assert "--values" in line


@pytest.mark.parametrize("sweep", ["baseline-length", "baseline-distance"])
def test_baseline_sweeps_reject_three_tps(sweep: str, capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", sweep, "--values", "100", f"--tps={THREE_TPS}"], capsys)
    assert "--tps" in line
    assert "3 TPs" in line


def test_empty_values_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "transit-time", "--values", ","], capsys)
    assert "--values" in line


@pytest.mark.parametrize(
    ("sweep", "value"), [("transit-time", "-1"), ("baseline-length", "0"), ("range-errors", "nan")]
)
def test_bad_swept_value_is_an_error(sweep: str, value: str, capsys: pytest.CaptureFixture[str]) -> None:
    handler_error(["study", sweep, f"--values={value}"], capsys)


def test_coincident_tps_are_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    line = handler_error(["study", "transit-time", "--values", "0", "--tps", "1,2;1,2"], capsys)
    assert "TP1" in line


@pytest.mark.parametrize("bad_plot", ["fig.nosuchformat", "a_file/fig.png"])
def test_unwritable_plot_is_a_one_line_error(bad_plot: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # main()'s contract: "Errors become one line on stderr and a non-zero exit code."
    (tmp_path / "a_file").write_text("not a directory\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    code = main(["study", "single-run", "--plot", str(tmp_path / bad_plot)])  # must not raise
    _, err = capsys.readouterr()
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("coopnav study: error: ")
    assert sorted(p.name for p in tmp_path.iterdir()) == before

"""The dispatcher imports a sub-command's code only when that command runs."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from coopnav.cli import main as main_module
from coopnav.cli.main import EXIT_USAGE, command_name, main, plugin_summary

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = ("bench", "convert", "inspect", "sim", "smooth", "study")


def _run(args: list[str]) -> subprocess.CompletedProcess[str]:
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, cwd=ROOT,
                          check=False, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.startswith("usage: coopnav"), done.stdout
    return done


def importtime_modules(*argv: str) -> set[str]:
    """The modules ``python -X importtime -m coopnav.cli.main ARGV`` reports importing.

    ``-X importtime`` times import statements, not ``importlib.import_module``
    (which loads entry points), so a plugin module itself may be missing here;
    whatever it imports is not.
    """
    done = _run(["-X", "importtime", "-m", "coopnav.cli.main", *argv])
    names = [line.split("|")[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")]
    assert names, "no -X importtime output"
    return set(names[1:])  # the first is the column header


_DUMP_MODULES = """
import atexit, runpy, sys
atexit.register(lambda: sys.stderr.write("\\n".join(["MODULES", *sorted(sys.modules)]) + "\\n"))
runpy.run_module("coopnav.cli.main", run_name="__main__", alter_sys=True)
"""


def loaded_modules(*argv: str) -> set[str]:
    """Every module in ``sys.modules`` when ``coopnav ARGV`` exits, in a fresh process."""
    err = _run(["-c", _DUMP_MODULES, *argv]).stderr
    return set(err[err.index("MODULES\n") :].splitlines()[1:])


def roots(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def test_inspect_help_loads_no_simulator_benchmark_plotting_graph_or_ray_code() -> None:
    for loaded in (importtime_modules("inspect", "--help"), loaded_modules("inspect", "--help")):
        assert not roots(loaded) & {"sim", "benchmarks", "matplotlib", "gtsam", "ray"}
        assert not {"coopnav.cli.inspect_run", "rosbags"} & (loaded | roots(loaded))
    assert "coopnav.cli.inspect" in loaded


def test_top_level_help_lists_every_command_without_loading_any() -> None:
    loaded = loaded_modules("--help")
    assert not roots(loaded) & {"sim", "benchmarks", "matplotlib", "gtsam", "rosbags"}
    assert not {f"coopnav.cli.{name}" for name in COMMANDS} & loaded


@pytest.mark.parametrize(
    ("command", "own", "not_loaded"),
    [
        ("sim", {"sim.cli"}, {"sim.cli_run", "sim.engine", "sim.scenario", "rosbags", "gtsam"}),
        ("study", {"sim.study.cli"}, {"sim.study.cli_run", "sim.study.report", "matplotlib", "tqdm"}),
        ("bench", {"benchmarks.cli"}, {"benchmarks.plaza_bench", "benchmarks.thesis_study", "sim", "matplotlib"}),
        ("smooth", {"coopnav.cli.smooth"}, {"coopnav.cli.smooth_run", "coopnav.pipeline", "matplotlib", "rosbags"}),
    ],
)
def test_a_commands_help_loads_its_arguments_not_its_implementation(
    command: str, own: set[str], not_loaded: set[str]
) -> None:
    loaded = loaded_modules(command, "--help")
    assert own <= loaded
    assert not not_loaded & (loaded | roots(loaded))
    other_plugins = {"sim", "benchmarks"} - roots({next(iter(own))})
    assert not roots(loaded) & other_plugins


def test_top_level_help_gives_each_command_its_docstring_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "inspect      what a log holds and what coopnav can use of it." in out
    assert all(f"    {name} " in out for name in COMMANDS)


def test_an_unknown_command_is_one_line_listing_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["-v", "smoth", "log.bag"])
    assert exc.value.code == EXIT_USAGE
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("coopnav: error: argument COMMAND: invalid choice: 'smoth' (choose from ")
    assert all(repr(name) in lines[0] for name in COMMANDS)


def test_two_plugins_with_one_name_are_refused_naming_both(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    group = "coopnav.commands"
    eps = [EntryPoint("sim", "sim.cli:register", group), EntryPoint("sim", "othersim.cli:register", group)]
    monkeypatch.setattr(main_module, "entry_points", lambda group: eps)
    with pytest.raises(SystemExit) as exc:
        main(["sim", "x.toml"])
    assert exc.value.code == EXIT_USAGE
    err = capsys.readouterr().err.strip()
    assert err == (
        "coopnav: error: two installed plugins provide the command 'sim' (sim.cli:register and "
        "othersim.cli:register); uninstall one of them (see 'coopnav --help')"
    )


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["inspect", "log.bag"], "inspect"),
        (["-v", "-q", "smooth", "--lv", "a"], "smooth"),
        (["-vv", "--", "sim"], "sim"),
        (["--version"], None),
        (["--"], None),
        ([], None),
    ],
)
def test_the_command_is_the_first_argument_that_is_not_an_option(argv: list[str], expected: str | None) -> None:
    assert command_name(argv) == expected


def test_a_summary_is_the_docstrings_first_line_without_the_usage(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pkg = tmp_path / "lazyplug"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("raise RuntimeError('the package must not be imported')\n")
    (pkg / "cmd.py").write_text('"""``coopnav cmd X``: does the ``thing``.\n\nMore.\n"""\nraise RuntimeError\n')
    (pkg / "bare.py").write_text("x = 1\n")
    (pkg / "broken.py").write_text('"""Unfinished\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    assert plugin_summary("lazyplug.cmd") == "does the thing."
    assert plugin_summary("lazyplug.bare") is None
    assert plugin_summary("lazyplug.broken") is None
    assert plugin_summary("lazyplug.absent") is None
    assert plugin_summary("no_such_package_here.cmd") is None
    assert "lazyplug" not in sys.modules


def test_python_dash_m_coopnav_is_the_command() -> None:
    """``python -m coopnav`` runs the same dispatcher as the ``coopnav`` script (and its exit code)."""
    assert _run(["-m", "coopnav", "--help"]).stdout == _run(["-m", "coopnav.cli.main", "--help"]).stdout

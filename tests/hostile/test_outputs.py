"""Hostile ``--out`` values: one line, exit 1, nothing left behind, no input touched, no runs mixed."""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path
from typing import Any

import pytest
from filetree import digest

from coopnav.cli import smooth_run
from coopnav.cli.main import main
from coopnav.plots.render import figure_bytes
from sim.cli_run import simulate
from sim.scenario import SCENARIOS_DIR, load_scenario

SIM = ["sim", "thesis-raster", "--duration", "5"]
#: The smoothers quick enough to run many times on a small log.
QUICK = ["--estimator", "ekf", "--estimator", "closed-form"]


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory holding ``bag/mission.bag`` and the ROS2 bag ``db3/mission/`` of one short mission."""
    root = tmp_path_factory.mktemp("hostile-logs")
    drift = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=300, seed=5)
    simulate(drift, root / "bag", show_progress=False, log_format="bag")
    simulate(drift, root / "db3", show_progress=False, log_format="db3")
    return root


def entries(path: Path) -> list[str]:
    """Everything under ``path``, hidden entries included."""
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def one_line(capsys: pytest.CaptureFixture[str], command: str) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"coopnav {command}: error: ")
    return lines[0].removeprefix(f"coopnav {command}: error: ")


# --- unwritable destinations -----------------------------------------------------------------------


@pytest.mark.parametrize(("out", "expected"), [
    ("taken", "--out {out} exists and is not a directory; choose a directory path"),
    ("taken/sub", "--out {out}: {tmp}/taken is a file, not a directory; choose another path"),
    ("taken/sub/deeper", "--out {out}: {tmp}/taken is a file, not a directory; choose another path"),
])  # fmt: skip
def test_sim_out_at_or_under_a_file(
    out: str, expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "taken").write_text("mine\n")
    assert main([*SIM, "--out", str(tmp_path / out)]) == 1
    assert one_line(capsys, "sim") == expected.format(out=tmp_path / out, tmp=tmp_path)
    assert entries(tmp_path) == ["taken"]
    assert (tmp_path / "taken").read_text() == "mine\n"


def test_sim_out_with_a_name_too_long(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*SIM, "--out", str(tmp_path / ("n" * 300) / "out")]) == 1
    line = one_line(capsys, "sim")
    assert line.startswith(f"--out {tmp_path / ('n' * 300) / 'out'}: a name of 300 bytes ({'n' * 40}...) is longer")
    assert line.endswith("is longer than the 255 a file system allows; choose a shorter name")
    assert entries(tmp_path) == []


@pytest.mark.parametrize("command", ["sim", "smooth"])
def test_out_through_a_symlink_loop(
    command: str, logs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Python 3.11's ``Path.resolve`` raises ``RuntimeError`` on a loop: it was a traceback."""
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    argv = [*SIM] if command == "sim" else ["smooth", str(logs / "bag" / "mission.bag"), *QUICK]
    assert main([*argv, "--out", str(loop)]) == 1
    assert "symbolic link loop" in one_line(capsys, command)
    assert entries(tmp_path) == ["loop"]


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes into read-only directories")
def test_sim_out_in_a_read_only_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    try:
        assert main([*SIM, "--out", str(locked / "new" / "out")]) == 1
        assert "Permission denied; choose a writable path" in one_line(capsys, "sim")
        assert entries(tmp_path) == ["locked"]
    finally:
        locked.chmod(0o755)


@pytest.mark.parametrize("code", [errno.EROFS, errno.EACCES, errno.ENAMETOOLONG, errno.ENOSPC, errno.EFBIG])
@pytest.mark.parametrize("where", ["staging", "publishing"])
def test_any_os_error_is_one_line_and_leaves_nothing(
    code: int, where: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def fail(*_: Any, **__: Any) -> Any:
        raise OSError(code, os.strerror(code))

    if where == "staging":
        monkeypatch.setattr(tempfile, "mkdtemp", fail)
    else:
        monkeypatch.setattr(os, "rename", fail)
    assert main([*SIM, "--out", str(tmp_path / "new" / "out")]) == 1
    assert one_line(capsys, "sim").startswith(f"cannot write {tmp_path / 'new' / 'out'}: {os.strerror(code)}; ")
    assert entries(tmp_path) == []  # no out, no staging, no lock, not even the "new" made for it


# --- nothing replaced, nothing mixed ---------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["bag", "jsonl"])
def test_a_second_sim_does_not_replace_the_first(fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main([*SIM, "--format", fmt, "--out", str(out)]) == 0
    before = digest(out)
    capsys.readouterr()
    assert main([*SIM, "--format", fmt, "--seed", "7", "--out", str(out)]) == 1
    assert "exists and is not empty; choose a new directory or pass --overwrite" in one_line(capsys, "sim")
    assert digest(out) == before


def test_a_second_smooth_is_refused_and_overwrite_leaves_no_earlier_folder(
    logs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, out = logs / "bag" / "mission.bag", tmp_path / "out"
    assert main(["smooth", str(log), *QUICK, "--out", str(out)]) == 0
    first = digest(out)
    capsys.readouterr()
    assert main(["smooth", str(log), "--estimator", "ekf", "--out", str(out)]) == 1
    assert one_line(capsys, "smooth") == (
        f"--out {out} exists and is not empty; choose a new directory or pass --overwrite to replace it"
    )
    assert digest(out) == first
    assert main(["smooth", str(log), "--estimator", "ekf", "--out", str(out), "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["ekf", "smooth.json", "smooth.png"]  # no closed-form/
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging, lock or old copy beside it


def test_outputs_appear_all_at_once(
    logs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    seen: list[list[str]] = []

    def watch(*args: Any, **kwargs: Any) -> bytes:  # the last output made: everything else is staged by now
        seen.append(sorted(p.name for p in tmp_path.iterdir()))
        return figure_bytes(*args, **kwargs)

    monkeypatch.setattr(smooth_run, "figure_bytes", watch)
    assert main(["smooth", str(logs / "bag" / "mission.bag"), *QUICK, "--out", str(out)]) == 0
    assert len(seen) == 1
    assert "out" not in seen[0]
    assert [n for n in seen[0] if n.startswith(".out.staging-")]
    assert sorted(p.name for p in out.iterdir()) == ["closed-form", "ekf", "smooth.json", "smooth.png"]


# --- the inputs are only read ----------------------------------------------------------------------


@pytest.mark.parametrize(("given", "out", "expected"), [
    ("db3/mission", "db3/mission/out", "--out {out} is inside the input {given}; choose a directory outside it"),
    ("db3/mission/mission.db3", "db3/mission/o", "--out {out} is inside the input {tmp}/db3/mission; choose a "
                                                 "directory outside it"),
    ("bag/mission.bag", "bag/mission.bag", "--out {out} is the input itself; choose another directory"),
    ("bag/mission.bag", "bag", "--out {out} holds the input {given}; choose a directory that does not"),
])  # fmt: skip
@pytest.mark.parametrize("overwrite", [False, True])
def test_out_overlapping_the_input_is_refused_and_the_input_unchanged(
    given: str, out: str, expected: str, overwrite: bool, logs: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = {name: digest(logs / name) for name in ("bag", "db3")}
    extra = ["--overwrite"] if overwrite else []
    assert main(["smooth", str(logs / given), "--estimator", "ekf", "--out", str(logs / out), *extra]) == 1
    assert one_line(capsys, "smooth") == expected.format(out=logs / out, given=logs / given, tmp=logs)
    assert {name: digest(logs / name) for name in ("bag", "db3")} == before

"""Faults while writing: SIGKILL and SIGTERM, a concurrent run, a file-size limit, an interrupted publish."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from filetree import digest

from coopnav.cli.main import main
from coopnav.cli.signals import SIGNAL_EXIT_BASE
from coopnav.errors import OutputError
from coopnav.io.publish import claim_output
from sim import cli_run

pytestmark = pytest.mark.skipif(os.name != "posix", reason="signals, flock and rlimits are POSIX")

ROOT = Path(__file__).resolve().parents[2]
SIM = ["sim", "thesis-raster", "--duration", "5"]
#: A mission long enough to still be running whenever the test stops it (it never runs to the end).
LONG_SIM = ["sim", "ftl-drift", "--duration", "7200"]
#: How long a child may take to start writing on a loaded machine before the test gives up (not a timing check).
START_DEADLINE_S = 180.0
_POLL_S = 0.05


def coopnav(args: list[str], preexec_fn: Callable[[], None] | None = None) -> subprocess.Popen[str]:
    env = os.environ | {"PYTHONPATH": str(ROOT), "PYTHONDONTWRITEBYTECODE": "1"}
    # preexec_fn runs before the child's interpreter starts; the tests start no threads that could hold a lock.
    return subprocess.Popen(
        [sys.executable, "-m", "coopnav.cli.main", *args], env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=preexec_fn,  # noqa: PLW1509
    )  # fmt: skip


def wait_for_staging(proc: subprocess.Popen[str], parent: Path, name: str) -> Path:
    deadline = time.monotonic() + START_DEADLINE_S
    while time.monotonic() < deadline:
        found = sorted(parent.glob(f".{name}.staging-*"))
        if found:
            return found[0]
        if proc.poll() is not None:
            pytest.fail(f"coopnav ended before staging: {proc.communicate()}")
        time.sleep(_POLL_S)
    proc.kill()
    pytest.fail("coopnav never started staging")


def names(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir())


# --- killed runs -----------------------------------------------------------------------------------


def test_a_concurrent_run_fails_fast_and_after_sigkill_the_next_run_removes_the_staging(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    proc = coopnav([*LONG_SIM, "--out", str(out)])
    stage = wait_for_staging(proc, tmp_path, "out")
    assert main([*SIM, "--out", str(out)]) == 1  # a concurrent run stops at once, and the first goes on
    assert "is being written by another run" in capsys.readouterr().err
    assert proc.poll() is None
    proc.kill()
    proc.communicate()
    assert not out.exists()
    assert stage.exists()  # SIGKILL runs no cleanup: the next run's job
    assert main([*SIM, "--out", str(out)]) == 0
    assert names(tmp_path) == ["out"]  # the stale staging and lock file are gone
    assert names(out) == ["mission.bag", "report_fv.csv", "report_lv.csv", "summary.json"]


def test_sigterm_cleans_up_and_exits_128_plus_the_signal(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = coopnav([*LONG_SIM, "--out", str(out)])
    wait_for_staging(proc, tmp_path, "out")
    proc.terminate()
    _, err = proc.communicate()
    assert proc.returncode == SIGNAL_EXIT_BASE + signal.SIGTERM
    assert err.strip().splitlines()[-1] == "coopnav sim: terminated"
    assert "Traceback" not in err
    assert names(tmp_path) == []  # no out, no staging, no lock


def test_ctrl_c_while_writing_is_one_line_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def interrupted(*_: Any) -> str:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_run, "format_csv", interrupted)  # the reports, written after the log
    assert main([*SIM, "--out", str(tmp_path / "new" / "out")]) == SIGNAL_EXIT_BASE + signal.SIGINT
    assert capsys.readouterr().err == "coopnav sim: interrupted\n"
    assert names(tmp_path) == []


# --- a concurrent run ------------------------------------------------------------------------------


def test_a_second_run_while_one_holds_the_lock_fails_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import fcntl  # noqa: PLC0415 (POSIX only, like this module)

    out = tmp_path / "out"
    lock = tmp_path / ".out.lock"
    with lock.open("w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # what a running coopnav holds
        assert main([*SIM, "--out", str(out)]) == 1
        err = capsys.readouterr().err.strip()
        assert err == (f"coopnav sim: error: --out {out} is being written by another run (it holds {lock}); "
                       "wait for it to finish or choose another directory")  # fmt: skip
        assert not out.exists()
    lock.unlink()
    assert main([*SIM, "--out", str(out)]) == 0


# --- a file-size limit -----------------------------------------------------------------------------

#: Smaller than any of the short mission's logs, larger than every file Python needs to start.
FSIZE_LIMIT = 16 * 1024


def _small_files() -> None:
    import resource  # noqa: PLC0415 (POSIX only, like this module)

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # so a write past the limit fails with EFBIG, not kills
    resource.setrlimit(resource.RLIMIT_FSIZE, (FSIZE_LIMIT, FSIZE_LIMIT))


@pytest.mark.parametrize(("fmt", "expected"), [
    ("bag", "File too large; raise the file-size limit (ulimit -f) or choose another disk"),
    ("db3", "the database failed (disk I/O error); check the free space and file-size limit"),
])  # fmt: skip
def test_a_file_size_limit_is_one_line_and_leaves_nothing(fmt: str, expected: str, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = coopnav(["sim", "thesis-raster", "--duration", "60", "--format", fmt, "--out", str(out)], _small_files)
    _, err = proc.communicate()
    assert proc.returncode == 1
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"coopnav sim: error: cannot write {out}")
    assert lines[0].endswith(expected)
    assert names(tmp_path) == []


# --- an interrupted publish ------------------------------------------------------------------------


def _publish_run(out: Path, seed: int) -> int:
    return main([*SIM, "--seed", str(seed), "--out", str(out), "--overwrite"])


def _renames_failing(monkeypatch: pytest.MonkeyPatch, failing: set[int], error: BaseException) -> None:
    """Make the publish step's renames number ``failing`` (1: old aside, 2: new in, 3: old back) raise."""
    real, calls = os.rename, [0]

    def rename(src: Any, dst: Any) -> None:
        calls[0] += 1
        if calls[0] in failing:
            raise error
        real(src, dst)

    monkeypatch.setattr(os, "rename", rename)


@pytest.mark.parametrize("failing", [{1}, {2}])
@pytest.mark.parametrize("error", [OSError(5, "Input/output error"), KeyboardInterrupt()])
def test_an_interrupted_overwrite_keeps_the_old_output_whole(
    failing: set[int], error: BaseException, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    out = tmp_path / "out"
    assert main([*SIM, "--out", str(out)]) == 0
    before = digest(out)
    _renames_failing(monkeypatch, failing, error)
    interrupted = isinstance(error, KeyboardInterrupt)
    assert _publish_run(out, 8) == (SIGNAL_EXIT_BASE + signal.SIGINT if interrupted else 1)
    assert ("interrupted" if interrupted else "Input/output error") in capsys.readouterr().err
    assert digest(out) == before
    assert names(tmp_path) == ["out"]


def test_an_overwrite_that_cannot_put_the_old_back_leaves_it_aside_for_the_next_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main([*SIM, "--out", str(out)]) == 0
    before = digest(out)
    with monkeypatch.context() as m:
        _renames_failing(m, {2, 3}, OSError(5, "Input/output error"))
        assert _publish_run(out, 8) == 1
    assert not out.exists()  # absent, never partial
    assert [n for n in names(tmp_path) if n.startswith(".out.old-")]
    # The next run puts the old output back first, then sees it like any other.
    with pytest.raises(OutputError, match="exists and is not empty"), claim_output(out):
        pass
    assert digest(out) == before
    assert names(tmp_path) == ["out"]

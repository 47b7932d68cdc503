"""coopnav.io.publish: a claimed output directory, staged beside it and published with one rename."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest

from coopnav.errors import OutputError
from coopnav.io.publish import claim_output, staged_files


def names(directory: Path) -> list[str]:
    """Every entry of ``directory`` (recursively, relative, sorted), hidden ones included."""
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*"))


def publish(dest: Path, files: dict[str, str], **kwargs: Any) -> None:
    with claim_output(dest, **kwargs) as claim, claim.staging() as stage:
        for name, text in files.items():
            (stage / name).parent.mkdir(parents=True, exist_ok=True)
            (stage / name).write_text(text)


# --- claim_output ----------------------------------------------------------------------------------


def test_a_new_directory_appears_with_every_file_and_nothing_beside_it(tmp_path: Path) -> None:
    dest = tmp_path / "a" / "out"
    with claim_output(dest) as claim:
        assert claim.lock_path.exists()
        with claim.staging() as stage:
            (stage / "x.txt").write_text("x\n")
            (stage / "sub").mkdir()
            (stage / "sub" / "y.txt").write_text("y\n")
            assert not dest.exists()  # nothing appears before the block ends
            assert stage.parent == dest.parent
            assert stage.name.startswith(".out.staging-")
    assert names(tmp_path) == ["a", "a/out", "a/out/sub", "a/out/sub/y.txt", "a/out/x.txt"]


def test_the_directory_gets_the_usual_umask_mode(tmp_path: Path) -> None:
    publish(tmp_path / "out", {"x": ""})
    (tmp_path / "plain").mkdir()
    assert (tmp_path / "out").stat().st_mode == (tmp_path / "plain").stat().st_mode


def test_an_empty_existing_directory_counts_as_absent(tmp_path: Path) -> None:
    (tmp_path / "out").mkdir()
    publish(tmp_path / "out", {"x": "x\n"})
    assert names(tmp_path) == ["out", "out/x"]


def test_a_non_empty_directory_is_refused_unless_overwritten(tmp_path: Path) -> None:
    publish(tmp_path / "out", {"old.txt": "old\n", "both.txt": "old\n"})
    with pytest.raises(OutputError, match="exists and is not empty; choose a new directory or pass --overwrite"):
        publish(tmp_path / "out", {"new.txt": "new\n"})
    assert names(tmp_path) == ["out", "out/both.txt", "out/old.txt"]
    publish(tmp_path / "out", {"new.txt": "new\n", "both.txt": "new\n"}, overwrite=True)
    assert names(tmp_path) == ["out", "out/both.txt", "out/new.txt"]  # whole: nothing of the old run
    assert (tmp_path / "out" / "both.txt").read_text() == "new\n"


def fail_while_staging(dest: Path, error: BaseException) -> None:
    with claim_output(dest) as claim, claim.staging() as stage:
        (stage / "x").write_text("x\n")
        raise error


def test_a_failing_block_publishes_nothing_and_removes_what_it_created(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="half way"):
        fail_while_staging(tmp_path / "new" / "out", RuntimeError("half way"))
    assert names(tmp_path) == []


def test_an_os_error_while_staging_is_one_output_error(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"cannot write .*out: No space left on device; free some space or choose an"):
        fail_while_staging(tmp_path / "out", OSError(28, "No space left on device"))
    assert names(tmp_path) == []


def test_os_errors_outside_staging_are_not_output_errors(tmp_path: Path) -> None:
    # Reading an input inside the claim fails as a read, not as "cannot write --out".
    with pytest.raises(FileNotFoundError), claim_output(tmp_path / "out"):
        (tmp_path / "missing").read_text()


@pytest.mark.parametrize(("out", "given", "expected"), [
    ("bag", "bag", "is the input itself"),
    ("bag/out", "bag", "is inside the input"),
    ("logs", "logs/mission.bag", "holds the input"),
])  # fmt: skip
def test_out_overlapping_an_input_is_refused(tmp_path: Path, out: str, given: str, expected: str) -> None:
    (tmp_path / "logs").mkdir()
    (tmp_path / "logs" / "mission.bag").write_bytes(b"log")
    (tmp_path / "bag").mkdir()
    before = names(tmp_path)
    for overwrite in (False, True):
        with pytest.raises(OutputError, match=expected):
            publish(tmp_path / out, {"x": ""}, overwrite=overwrite, inputs=[tmp_path / given])
    assert names(tmp_path) == before


def test_relative_and_absolute_spellings_of_the_input_are_one_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "bag").mkdir()
    monkeypatch.chdir(tmp_path / "bag")
    with pytest.raises(OutputError, match="is inside the input"):
        publish(Path("../bag/./out"), {"x": ""}, inputs=[tmp_path / "bag"])


def test_stale_staging_of_this_name_is_removed_and_others_are_kept(tmp_path: Path) -> None:
    for name in (".out.staging-abc123", ".out.staging-zz_9", ".out.staging-x.staging-y", ".other.staging-abc"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "half.bag").write_bytes(b"\0" * 100)
    publish(tmp_path / "out", {"x": ""})
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.staging-abc", ".out.staging-x.staging-y", "out"]


def test_an_overwrite_killed_between_its_renames_is_rolled_back(tmp_path: Path) -> None:
    aside = tmp_path / ".out.old-k1ll3d"
    aside.mkdir()
    (aside / "old.txt").write_text("old\n")
    with pytest.raises(OutputError, match="exists and is not empty"):  # the old run's output is back, whole
        publish(tmp_path / "out", {"new.txt": ""})
    assert names(tmp_path) == ["out", "out/old.txt"]


def test_a_set_aside_copy_beside_a_published_directory_is_removed(tmp_path: Path) -> None:
    publish(tmp_path / "out", {"new.txt": ""})
    (tmp_path / ".out.old-abc").mkdir()
    with claim_output(tmp_path / "out", overwrite=True):
        pass
    assert names(tmp_path) == ["out", "out/new.txt"]


def test_a_long_name_gets_short_sibling_names(tmp_path: Path) -> None:
    long = "n" * 250  # a valid name, too long for ".NAME.staging-XXXXXXXX"
    publish(tmp_path / long, {"x": ""})
    assert names(tmp_path) == [long, f"{long}/x"]


def test_a_name_longer_than_a_file_system_allows_names_the_limit(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"a name of 300 bytes \(n+\.\.\.\) is longer than the 255 a file system"):
        publish(tmp_path / ("n" * 300) / "out", {"x": ""})
    assert names(tmp_path) == []


def test_a_file_in_the_way_is_refused(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("mine\n")
    with pytest.raises(OutputError, match=r"exists and is not a directory"):
        publish(tmp_path / "f", {"x": ""}, overwrite=True)
    with pytest.raises(OutputError, match=r"/f is a file, not a directory; choose another path"):
        publish(tmp_path / "f" / "a" / "out", {"x": ""})
    assert names(tmp_path) == ["f"]
    assert (tmp_path / "f").read_text() == "mine\n"


def test_a_second_claim_on_the_same_destination_fails_at_once(tmp_path: Path) -> None:
    with claim_output(tmp_path / "out") as first:
        with pytest.raises(OutputError, match=r"is being written by another run .*; wait for it to finish"):
            publish(tmp_path / "out", {"x": ""})
        with first.staging() as stage:
            (stage / "first").write_text("")
    assert names(tmp_path) == ["out", "out/first"]  # the lock file went with the run


def test_a_lock_file_a_finishing_run_removed_is_not_trusted(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Between our open and our flock the holder finished and unlinked the file:
    # the lock we got is on a file no other run will see, so take it again.
    real_open = os.open
    opened: list[Any] = []

    def open_then_lose_the_file(path: Any, flags: int, mode: int = 0o777) -> int:
        fd = real_open(path, flags, mode)
        if not opened:
            os.unlink(path)
        opened.append(path)
        return fd

    monkeypatch.setattr(os, "open", open_then_lose_the_file)
    publish(tmp_path / "out", {"x": ""})
    assert len(opened) == 2
    assert names(tmp_path) == ["out", "out/x"]


# --- staged_files ----------------------------------------------------------------------------------


def test_staged_files_moves_every_file_in_on_success(tmp_path: Path) -> None:
    dest = tmp_path / "results"
    dest.mkdir()
    (dest / "unrelated.txt").write_text("keep me\n")
    (dest / "replaced.txt").write_text("old\n")
    with staged_files(dest) as stage:
        assert stage.parent == tmp_path
        (stage / "a.txt").write_text("a\n")
        (stage / "replaced.txt").write_text("new\n")
        (stage / "sub").mkdir()
        (stage / "sub" / "b.bin").write_bytes(b"b")
        assert not (dest / "a.txt").exists()  # nothing appears before the block ends
    assert names(tmp_path) == ["results", "results/a.txt", "results/replaced.txt", "results/sub",
                               "results/sub/b.bin", "results/unrelated.txt"]  # fmt: skip
    assert (dest / "replaced.txt").read_text() == "new\n"
    assert (dest / "unrelated.txt").read_text() == "keep me\n"


def test_staged_files_moves_nothing_when_the_block_raises(tmp_path: Path) -> None:
    dest = tmp_path / "results"
    dest.mkdir()
    (dest / "a.txt").write_text("old a\n")

    def produce_then_fail() -> None:
        with staged_files(dest) as stage:
            (stage / "a.txt").write_text("new a\n")
            (stage / "b.txt").write_text("b\n")
            raise RuntimeError("half way")

    with pytest.raises(RuntimeError, match="half way"):
        produce_then_fail()
    assert names(tmp_path) == ["results", "results/a.txt"]
    assert (dest / "a.txt").read_text() == "old a\n"


def test_staged_files_creates_the_destination(tmp_path: Path) -> None:
    with staged_files(tmp_path / "new" / "results") as stage:
        (stage / "x.txt").write_text("x\n")
    assert names(tmp_path) == ["new", "new/results", "new/results/x.txt"]


def test_staged_files_with_nothing_written_leaves_the_destination_alone(tmp_path: Path) -> None:
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "keep.txt").write_text("k\n")
    with staged_files(tmp_path / "results"):
        pass
    assert names(tmp_path) == ["results", "results/keep.txt"]


def test_dot_and_dot_dot_are_refused_as_the_working_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    for out, shown in ((".", tmp_path / "here"), ("..", tmp_path)):
        with pytest.raises(OutputError, match=f"--out {shown} holds the working directory; choose a directory"):
            publish(Path(out), {"x": ""}, overwrite=True)
    assert names(tmp_path) == ["here"]


def test_the_root_and_symbolic_links_are_refused(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="is the root directory; choose a directory below it"):
        publish(Path("/"), {"x": ""})
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with pytest.raises(OutputError, match="is a symbolic link; choose the directory it points to or another"):
        publish(tmp_path / "link", {"x": ""}, overwrite=True)
    assert names(tmp_path) == ["link", "real"]

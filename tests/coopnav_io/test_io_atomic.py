"""coopnav.io.atomic: outputs appear whole or not at all."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import IO, Any

import pytest

from coopnav.errors import OutputError
from coopnav.io.atomic import atomic_write_bytes, atomic_write_text, atomic_writer


def names(directory: Path) -> list[str]:
    """Every entry of ``directory`` (recursively, relative, sorted), hidden ones included."""
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*"))


def current_umask() -> int:
    """The process umask (read without changing it for longer than a moment)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# --- atomic_write_text / atomic_write_bytes ------------------------------------------------------


def test_write_text_writes_the_whole_file_and_no_temp_files(tmp_path: Path) -> None:
    text = "".join(f"line {i}: ünïcødé\n" for i in range(10_000))
    dest = tmp_path / "out.txt"
    assert atomic_write_text(dest, text) == dest
    assert dest.read_text(encoding="utf-8") == text
    assert names(tmp_path) == ["out.txt"]


def test_write_accepts_str_paths_and_creates_parent_directories(tmp_path: Path) -> None:
    dest = tmp_path / "a" / "b" / "out.bin"
    result = atomic_write_bytes(str(dest), b"\x00\x01\xff")
    assert result == dest
    assert dest.read_bytes() == b"\x00\x01\xff"
    assert names(tmp_path) == ["a", "a/b", "a/b/out.bin"]


def test_write_replaces_existing_content(tmp_path: Path) -> None:
    dest = tmp_path / "out.txt"
    dest.write_text("old content that is longer than the new\n")
    atomic_write_text(dest, "new\n")
    assert dest.read_text() == "new\n"
    assert names(tmp_path) == ["out.txt"]


def test_a_failed_write_removes_the_directories_it_created(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "kept").mkdir()

    def full_disk(*_: object, **__: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OutputError, match="No space left on device"):
        atomic_write_bytes(tmp_path / "kept" / "new" / "deeper" / "out.bin", b"x")
    assert names(tmp_path) == ["kept"]  # "new/deeper" was made for the file and goes with it


def test_a_file_where_a_directory_is_needed_is_named(tmp_path: Path) -> None:
    (tmp_path / "taken").write_text("mine\n")
    with pytest.raises(OutputError, match=r"cannot write .*x\.png: .*taken is a file, not a directory; choose another"):
        atomic_write_bytes(tmp_path / "taken" / "sub" / "x.png", b"")
    assert names(tmp_path) == ["taken"]


def test_empty_write(tmp_path: Path) -> None:
    dest = tmp_path / "empty"
    atomic_write_bytes(dest, b"")
    assert dest.read_bytes() == b""
    assert names(tmp_path) == ["empty"]


def test_failed_rename_keeps_old_content_and_removes_temp_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    dest = tmp_path / "out.txt"
    dest.write_text("old\n")

    def failing_replace(src: Any, dst: Any) -> None:
        raise OSError("simulated rename failure")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OutputError, match=r"cannot write .*out\.txt: simulated rename failure; choose a writable path"):
        atomic_write_text(dest, "new\n")
    assert dest.read_text() == "old\n"
    assert names(tmp_path) == ["out.txt"]


def test_failure_midway_through_writing_keeps_old_content(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    dest = tmp_path / "out.bin"
    dest.write_bytes(b"old")
    real_fdopen = os.fdopen

    class HalfWriter:
        """Writes half of what it is given, then fails like a full disk."""

        def __init__(self, fh: IO[bytes]) -> None:
            self.fh = fh

        def write(self, data: bytes) -> int:
            self.fh.write(data[: len(data) // 2])
            self.fh.flush()
            raise OSError(28, "No space left on device")

        def __enter__(self) -> HalfWriter:
            return self

        def __exit__(self, *exc: object) -> None:
            self.fh.close()

    def fdopen(fd: int, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        return HalfWriter(real_fdopen(fd, mode, *args, **kwargs))

    monkeypatch.setattr(os, "fdopen", fdopen)
    with pytest.raises(OutputError, match="No space left on device; free some space or choose another disk"):
        atomic_write_bytes(dest, b"new content" * 1000)
    assert dest.read_bytes() == b"old"
    assert names(tmp_path) == ["out.bin"]


def test_interrupt_during_rename_removes_temp_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    dest = tmp_path / "out.txt"

    def interrupted_replace(src: Any, dst: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted_replace)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(dest, "new\n")
    assert names(tmp_path) == []


def test_unencodable_text_leaves_nothing_behind(tmp_path: Path) -> None:
    dest = tmp_path / "out.txt"
    dest.write_text("old\n")
    with pytest.raises(UnicodeEncodeError):
        atomic_write_text(dest, "lone surrogate \ud800")
    assert dest.read_text() == "old\n"
    assert names(tmp_path) == ["out.txt"]


def test_new_file_gets_the_usual_umask_permissions(tmp_path: Path) -> None:
    # A plain open() would create the file with 0o666 & ~umask (0o644 under the
    # common umask 022); outputs meant to be shared should not become owner-only.
    dest = atomic_write_text(tmp_path / "out.txt", "x\n")
    assert stat.S_IMODE(dest.stat().st_mode) == 0o666 & ~current_umask()


def test_overwrite_keeps_the_destination_permissions(tmp_path: Path) -> None:
    dest = tmp_path / "out.txt"
    dest.write_text("old\n")
    dest.chmod(0o644)
    atomic_write_text(dest, "new\n")
    assert stat.S_IMODE(dest.stat().st_mode) == 0o644


# --- atomic_writer --------------------------------------------------------------------------------


def test_the_streamed_file_appears_only_when_the_block_ends(tmp_path: Path) -> None:
    dest = tmp_path / "new" / "out.bin"
    with atomic_writer(dest) as fh:
        fh.write(b"first ")
        assert not dest.exists()  # nothing at the destination while the block writes
        fh.write(b"second")
    assert dest.read_bytes() == b"first second"
    assert names(tmp_path) == ["new", "new/out.bin"]


def write_then_fail(dest: Path) -> None:
    with atomic_writer(dest) as fh:
        fh.write(b"partial")
        raise ValueError("stop")


def test_a_block_that_raises_leaves_the_old_file_and_no_new_directory(tmp_path: Path) -> None:
    dest = tmp_path / "out.bin"
    dest.write_bytes(b"old")
    with pytest.raises(ValueError, match=r"^stop$"):
        write_then_fail(dest)
    assert dest.read_bytes() == b"old"
    assert names(tmp_path) == ["out.bin"]
    with pytest.raises(ValueError, match=r"^stop$"):
        write_then_fail(tmp_path / "made" / "x.bin")
    assert names(tmp_path) == ["out.bin"]

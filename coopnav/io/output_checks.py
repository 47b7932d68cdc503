"""Whether an output directory may be written: its name, its place beside the inputs, what it holds now."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from coopnav.errors import OutputError


def resolved(path: Path) -> Path:
    """``path`` made absolute with its links followed.

    Raises:
        OutputError: For a symbolic link loop (Python 3.11's ``resolve`` raises
            ``RuntimeError`` for one, later versions ``OSError``).
    """
    try:
        return path.resolve()
    except (RuntimeError, OSError) as exc:
        raise OutputError(f"--out {path}: a symbolic link loop on the way; choose a path without one") from exc


def named(dest: Path) -> Path:
    """``dest`` with a name of its own (``.`` and ``..`` resolved), so that it can have siblings.

    Raises:
        OutputError: For the root directory, which has no parent to stage in.
    """
    if dest.name in ("", ".."):  # "." (Path normalises it to ""), "..", or the root
        dest = resolved(dest)
    if not dest.name:
        raise OutputError(f"--out {dest} is the root directory; choose a directory below it")
    return dest


def is_absent(dest: Path) -> bool:
    """Whether the destination is missing or an empty directory (which a rename replaces)."""
    if not dest.is_dir():
        return not dest.exists()
    with os.scandir(dest) as entries:
        return next(entries, None) is None


def check_destination(dest: Path, inputs: Sequence[Path], *, overwrite: bool, shared: bool) -> None:
    """Refuse a destination that may not be written (see each message's fix).

    Args:
        dest: The destination directory (its own name: :func:`named`).
        inputs: Files and directories the run reads: ``dest`` may neither be, lie inside nor hold one.
        overwrite: Whether an existing non-empty ``dest`` may be replaced.
        shared: A folder collecting several producers' files (its contents are expected).

    Raises:
        OutputError: Naming the problem and its fix.
    """
    resolved_dest = resolved(dest)
    for given in inputs:
        source = resolved(given)
        if resolved_dest == source:
            raise OutputError(f"--out {dest} is the input itself; choose another directory")
        if resolved_dest.is_relative_to(source):
            raise OutputError(f"--out {dest} is inside the input {given}; choose a directory outside it")
        if source.is_relative_to(resolved_dest):
            raise OutputError(f"--out {dest} holds the input {given}; choose a directory that does not")
    if dest.exists() and not dest.is_dir():
        raise OutputError(f"--out {dest} exists and is not a directory; choose a directory path")
    if shared:  # files are moved into it, through a link too
        return
    if dest.is_symlink():  # publishing renames onto the link itself, never into where it points
        raise OutputError(f"--out {dest} is a symbolic link; choose the directory it points to or another")
    # Publishing renames it: the shell would be left in a deleted directory.
    if Path.cwd().is_relative_to(resolved_dest):
        raise OutputError(f"--out {dest} holds the working directory; choose a directory outside it")
    if not overwrite and not is_absent(dest):
        raise OutputError(
            f"--out {dest} exists and is not empty; choose a new directory or pass --overwrite to replace it"
        )

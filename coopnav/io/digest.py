"""SHA-256 digests of input files, so an output can name exactly what it was made from.

A file is read in chunks through the input door (:func:`~coopnav.io.inputs.open_input`),
never whole: a bag may be larger than memory. A directory (a ROS2 bag) is every
regular file under it, each by its path relative to the directory, in sorted order,
so the same bag gives the same digests wherever it lies.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from coopnav.errors import CoopnavError
from coopnav.io.inputs import is_directory, open_input, os_error_message


def file_sha256(path: Path, what: str, error: type[CoopnavError]) -> str:
    """The SHA-256 of one file's contents, as hex.

    Args:
        path: The file.
        what: What it is, for messages.
        error: The error class to raise.

    Returns:
        64 hex digits.

    Raises:
        CoopnavError: ``error``, if the input door refuses the file or reading it fails.
    """
    with open_input(path, what, error) as fh:
        try:
            return hashlib.file_digest(fh, "sha256").hexdigest()  # reads in chunks
        except OSError as exc:
            raise error(os_error_message(path, what, exc)) from None


def input_sha256(path: Path, what: str, error: type[CoopnavError]) -> dict[str, str]:
    """The SHA-256 of a file, or of every regular file under a directory.

    Args:
        path: A file or a directory.
        what: What it is, for messages.
        error: The error class to raise.

    Returns:
        ``{file name: hex digest}``: the file's own name for a file, the paths relative to
        the directory (POSIX form, sorted) for a directory.

    Raises:
        CoopnavError: ``error``, if the input door refuses a file or reading one fails.
    """
    if not is_directory(path, error):
        return {path.name: file_sha256(path, what, error)}
    files = sorted(p for p in path.rglob("*") if not is_directory(p, error))
    return {p.relative_to(path).as_posix(): file_sha256(p, what, error) for p in files}

"""One fingerprint of a file or directory tree, for tests that promise an input is left untouched."""

from __future__ import annotations

import hashlib
from pathlib import Path


def digest(path: Path) -> str:
    """A hash of a file's bytes, or of a directory's every name and byte (so a new file counts too).

    Args:
        path: A file or a directory.

    Returns:
        The hex SHA-256.
    """
    h = hashlib.sha256()
    for p in sorted([path, *path.rglob("*")]) if path.is_dir() else [path]:
        h.update(str(p.relative_to(path)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()

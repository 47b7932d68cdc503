"""The lock file that serialises the runs writing one destination (:mod:`coopnav.io.publish`).

Locking uses ``fcntl.flock`` and so is POSIX-only; elsewhere runs are not
serialised (the lock file is still made and removed).
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from coopnav.io.atomic import new_file_mode

if sys.platform != "win32":
    import fcntl

#: Tries at a lock whose file a finishing run removed under us (each try is another run finishing).
LOCK_TRIES = 3


def lock(path: Path, wait: bool) -> int | None:
    """Open and lock ``path``; ``None`` if another process holds it (and ``wait`` is false).

    The lock file is removed on release, so a locker checks that it locked the
    file still at ``path``, not one a finishing run has just unlinked.

    Args:
        path: The lock file (created if missing).
        wait: Wait for another holder to release it, rather than give up at once.

    Returns:
        The open, locked descriptor, or ``None``.
    """
    for _ in range(LOCK_TRIES):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, new_file_mode(path))
        if sys.platform == "win32":  # no flock: runs are not serialised there
            return fd
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        with contextlib.suppress(FileNotFoundError):
            if os.path.samestat(os.fstat(fd), os.stat(path)):
                return fd
        os.close(fd)
    return None


def release(path: Path, fd: int) -> None:
    """Remove the lock file and close (so unlock) it; a file already gone is no error.

    Args:
        path: The lock file.
        fd: Its descriptor from :func:`lock`.
    """
    with contextlib.suppress(OSError):
        os.unlink(path)
    os.close(fd)

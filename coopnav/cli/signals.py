"""SIGTERM as an exception, so a terminated command cleans up as after an error.

``kill PID`` (and a scheduler's time limit, or ``timeout``) sends SIGTERM, whose
default action ends the process at once: no ``finally`` block runs and staged
outputs stay on disk. While :func:`terminate_raises` is active the signal
raises :class:`Terminated` instead, which unwinds through every ``finally`` and
``with`` block. (SIGKILL cannot be caught; the next run into the same
destination removes what it leaves, see :mod:`coopnav.io.publish`.)
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType

#: The exit code of a process ended by a signal, by shell convention: 128 plus the signal number.
SIGNAL_EXIT_BASE = 128


class Terminated(SystemExit):
    """SIGTERM arrived; exits with code 128 + SIGTERM once everything has unwound."""


@contextlib.contextmanager
def terminate_raises() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` for the block (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    owner = os.getpid()

    def terminate(signum: int, frame: FrameType | None) -> None:
        if os.getpid() != owner:  # a forked child inherited the handler: die as it would have
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        raise Terminated(SIGNAL_EXIT_BASE + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)

"""Making many small objects at once with Python's cyclic garbage collector paused.

CPython runs its cycle collector every 700 new container objects, and a full
collection (every object alive) each time the long-lived objects have grown
by a quarter. Making a log's records (a few hundred thousand frozen
dataclasses holding floats and strings) triggers dozens of such collections,
each walking everything alive: measured, a third of the time the records take.
The records hold no reference cycles, so the collector has nothing to find in
them; :func:`paused_gc` stops it while they are made and restores it after.
Reference counting still frees everything as usual.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector for the block (restored as it was, also on an error).

    Yields:
        Nothing; the block runs with the collector off.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()

"""Peak memory of a measured job: read in a fresh child process, from the kernel's high-water mark.

Linux carries ``getrusage``'s ``ru_maxrss`` across ``exec``, so a child spawned
by a large benchmark process reports at least the parent's size at the spawn
(measured: 197 MB for every child, whatever it did). ``VmHWM`` in
``/proc/self/status`` is the child's own peak.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
from typing import Any

_KIB_PER_MIB = 1024.0


def peak_rss_mb() -> float:
    """This process's peak resident set size so far (MiB): ``VmHWM``, or ``ru_maxrss`` without procfs."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / _KIB_PER_MIB
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / _KIB_PER_MIB


def run_child(code: str) -> dict[str, Any]:
    """Run Python ``code`` in a fresh interpreter and return the JSON object it prints last.

    Args:
        code: Statements that end by printing one JSON object on a line of its own
            (typically with :func:`peak_rss_mb` among its numbers).

    Returns:
        That object.
    """
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result

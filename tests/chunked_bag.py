"""A two-vehicle bag in coopnav's own topics large enough to span several storage chunks (shared by tests)."""

from __future__ import annotations

from pathlib import Path

from coopnav.io.bags import BagWriter
from coopnav.messages import NavSample, RangeMeasurement

#: Samples (the two vehicles alternate): ~2 MB of Odometry, more than one MCAP chunk.
N_SAMPLES = 3000
#: A range after every this many samples.
RANGE_EVERY = 100


def write_chunked(path: Path) -> Path:
    """Write the bag at ``path`` (its suffix picks the format); the two vehicles' samples tie in time."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with BagWriter(path, {}) as writer:
        for k in range(N_SAMPLES):
            t = 0.1 * (k // 2)
            writer.write(NavSample(t, ("lv", "fv")[k % 2], float(k), 1.0, 2.0, 0.5, 1.5))
            if k % RANGE_EVERY == 0:
                writer.write(RangeMeasurement(t, "fv", "lv", 50.0 + k, 1.0))
    return path

"""A two-vehicle bag in coopnav's own topics large enough to span several storage chunks (shared by tests)."""

from __future__ import annotations

from pathlib import Path

from rosbags.rosbag2 import Reader as Reader2
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_mcap import McapReader

from coopnav.io.bags import BagWriter
from coopnav.io.bags.bagfile import open_bag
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


def mcap_index(path: Path) -> tuple[Path, int, int]:
    """An MCAP bag's storage file, its chunk count and where its first chunk's first message index lies."""
    with open_bag(path) as r:
        (bag,) = r.readers
        assert isinstance(bag, Reader2)
        assert isinstance(bag.storage, DirectoryReader)
        (storage,) = bag.storage.storages
        assert isinstance(storage, McapReader)
        first = min(storage.chunks[0].message_index_offsets.values())
        return Path(str(storage.path)), len(storage.chunks), first

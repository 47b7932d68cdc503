"""coopnav's fallback typestore is built only for a bag without type definitions: never for the bags it writes."""

from __future__ import annotations

from pathlib import Path

import pytest

from coopnav.io.bags import BagWriter, bagfile, msgdefs
from coopnav.io.bags.bagfile import open_bag
from coopnav.io.log import read_log
from coopnav.messages import NavSample, RangeMeasurement


def _write(path: Path) -> Path:
    path.parent.mkdir(exist_ok=True)
    with BagWriter(path, {}) as writer:
        writer.write(NavSample(0.0, "fv", 1.0, 2.0, 3.0, 0.5, 1.5))
        writer.write(RangeMeasurement(1.0, "fv", "lv", 42.0, 1.0))
    return path


@pytest.mark.parametrize("name", ["run.bag", "db3/run.db3", "mcap/run.mcap"])
def test_reading_a_bag_with_definitions_never_builds_the_fallback(
    tmp_path: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _write(tmp_path / name)

    def refuse(ros1: bool) -> None:
        raise AssertionError(f"the fallback typestore was built (ros1={ros1})")

    monkeypatch.setattr(bagfile, "typestore", refuse)
    log = read_log(path)
    assert [type(r).__name__ for r in log.records] == ["NavSample", "RangeMeasurement"]
    assert log.records[1].range_m == 42.0  # type: ignore[union-attr]


@pytest.mark.parametrize("ros1", [True, False])
def test_the_fallback_rosbags_asks_for_is_coopnavs_typestore(tmp_path: Path, ros1: bool) -> None:
    path = _write(tmp_path / ("run.bag" if ros1 else "mcap/run.mcap"))
    with open_bag(path) as reader:
        assert reader.default_typestore is msgdefs.typestore(ros1)
        reader.default_typestore = None  # rosbags' constructor sets it: ignored
        assert reader.default_typestore is msgdefs.typestore(ros1)

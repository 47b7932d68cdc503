"""A bag's typestore built lazily (coopnav.io.bags.lazytypes) answers as rosbags' own, parsing each text once."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.typesys import get_types_from_msg

from coopnav.io.bags import BagWriter, lazytypes
from coopnav.io.bags.bagfile import BagError, iter_raw, open_bag
from coopnav.io.bags.msgdefs import typestore
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement


def _bag(path: Path) -> Path:
    with BagWriter(path, {"generator": "test"}) as writer:
        for k in range(20):
            t = 0.5 * k
            writer.write(NavSample(t, "lv", float(k), 2.0, 1.0, 0.3, 1.5))
            writer.write(NavSample(t, "fv", -float(k), 1.0, 2.0, -0.3, 1.2))
            writer.write(GroundTruth(t, "lv", float(k) + 0.1, 2.0, 1.0, 0.3))
            if k % 5 == 0:
                writer.write(RangeMeasurement(t, "fv", "lv", 10.0 + k, 1.0))
    return path


def test_each_distinct_definition_is_parsed_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = _bag(tmp_path / "run.bag")
    parsed: list[str] = []
    real = get_types_from_msg

    def counted(text: str, name: str) -> Any:
        parsed.append(name)
        return real(text, name)

    monkeypatch.setattr(lazytypes, "get_types_from_msg", counted)
    with open_bag(path) as reader:
        texts = {(c.msgdef.data, c.msgtype) for c in reader.connections}
        assert len(reader.connections) == 6  # three Odometry topics share one text
        assert sorted(parsed) == sorted(name for _, name in texts)
        assert len(parsed) == 3


def test_every_message_decodes_and_converts_as_rosbags_does(tmp_path: Path) -> None:
    path = _bag(tmp_path / "run.bag")
    with open_bag(path) as ours, AnyReader([path]) as theirs:
        assert isinstance(ours.typestore, lazytypes.LazyTypestore)
        assert sorted(ours.typestore.fielddefs) == sorted(theirs.typestore.fielddefs)
        raws = list(iter_raw(ours, path))
        assert len(raws) == 2 + 3 * 20 + 4  # metadata and map, the poses, the ranges
        for conn, _, raw in raws:
            mine, rosbags = ours.typestore, theirs.typestore
            msg = mine.deserialize_ros1(raw, conn.msgtype)
            assert repr(msg) == repr(rosbags.deserialize_ros1(raw, conn.msgtype))
            assert bytes(mine.serialize_ros1(msg, conn.msgtype)) == bytes(raw)
            cdr = mine.serialize_cdr(msg, conn.msgtype)
            assert bytes(cdr) == bytes(rosbags.serialize_cdr(msg, conn.msgtype))
            assert repr(mine.deserialize_cdr(cdr, conn.msgtype)) == repr(msg)


def test_a_definition_whose_hash_disagrees_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "wrong.bag"
    writer = Writer1(path)
    writer.open()
    text, digest = typestore(True).generate_msgdef("nav_msgs/msg/Odometry")
    conn = writer.add_connection("/lv/odom", "nav_msgs/msg/Odometry", msgdef=text, md5sum="0" * 32)
    writer.close()
    assert conn.digest == "0" * 32 != digest
    refused = r"wrong\.bag: cannot read the bag \(Message type 'nav_msgs/msg/Odometry' hash"
    with pytest.raises(BagError, match=refused), open_bag(path):
        pass

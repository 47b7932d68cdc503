"""Fixed-layout decoding (coopnav.io.bags.layout) against rosbags' own deserialiser, bit for bit, every field."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pytest
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from coopnav.io.bags import msgdefs
from coopnav.io.bags.layout import _FORMATS, fixed_columns, layout
from coopnav.io.bags.navtypes import DR_TYPES, TRUTH_TYPES

TYPES = sorted({*DR_TYPES, *TRUTH_TYPES, msgdefs.ACOUSTIC_RANGE})
N_MESSAGES = 50


def _random(store: Typestore, typename: str, rng: np.random.Generator, frame: str) -> Any:
    """A message of ``typename`` with a random value in every number and ``frame`` in every string."""
    values: dict[str, Any] = {}
    for name, spec in store.get_msgdef(typename).fields:
        kind, desc = cast("tuple[Nodetype, Any]", spec)
        if kind == Nodetype.NAME:
            values[name] = _random(store, desc, rng, frame)
            continue
        count, is_array = 1, kind == Nodetype.ARRAY
        if is_array:
            (_, desc), count = desc
        base: str = desc[0]
        if base == "string":
            values[name] = frame if count == 1 else [frame] * count
            continue
        dtype = np.dtype(_FORMATS[base])
        if dtype.kind == "f":
            drawn = rng.normal(0.0, 1e3, count).astype(dtype)
        else:
            info = np.iinfo(dtype)
            drawn = rng.integers(info.min, info.max, count, endpoint=True, dtype=dtype)
        if base == "bool":
            values[name] = bool(drawn[0] % 2)
        else:
            values[name] = drawn if is_array else drawn[0].item()
    return store.types[typename](**values)


def _field(msg: Any, path: str) -> Any:
    for name in path.split("."):
        msg = getattr(msg, name)
    return msg


def _serialised(store: Typestore, msgtype: str, ros1: bool, frame: str = "odom_ned") -> tuple[list[bytes], list[Any]]:
    rng = np.random.default_rng(sum(map(ord, msgtype)) + ros1)
    msgs = [_random(store, msgtype, rng, frame) for _ in range(N_MESSAGES)]
    raws = [bytes(store.serialize_ros1(m, msgtype) if ros1 else store.serialize_cdr(m, msgtype)) for m in msgs]
    return raws, [store.deserialize_ros1(r, msgtype) if ros1 else store.deserialize_cdr(r, msgtype) for r in raws]


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "cdr"])
@pytest.mark.parametrize("msgtype", TYPES)
def test_every_scalar_field_decodes_as_rosbags_does_bit_for_bit(msgtype: str, ros1: bool) -> None:
    store = msgdefs.typestore(ros1)
    raws, msgs = _serialised(store, msgtype, ros1)
    found = layout(store, msgtype, raws[0], ros1)
    assert found is not None
    assert found.size == len(raws[0])
    paths = sorted(found.fields)
    columns = fixed_columns(store, msgtype, raws, ros1, paths, msgs[0])
    assert columns is not None
    for path in paths:
        want = np.array([_field(m, path) for m in msgs], dtype=columns[path].dtype)
        assert want.tobytes() == columns[path].tobytes(), path


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "cdr"])
# The pose lies next to the frame strings (one gathered block with them), the twist far from them (one of its own).
@pytest.mark.parametrize("field", ["pose.pose.position.x", "twist.twist.linear.x"])
def test_messages_whose_strings_differ_are_left_to_rosbags(ros1: bool, field: str) -> None:
    store = msgdefs.typestore(ros1)
    same_length, msgs = _serialised(store, msgdefs.ODOMETRY, ros1, "odom_ned")
    other, _ = _serialised(store, msgdefs.ODOMETRY, ros1, "odom_enu")  # same length, other bytes
    longer, _ = _serialised(store, msgdefs.ODOMETRY, ros1, "odom")
    wanted = [field]
    assert fixed_columns(store, msgdefs.ODOMETRY, same_length, ros1, wanted, msgs[0]) is not None
    assert fixed_columns(store, msgdefs.ODOMETRY, [*same_length, other[0]], ros1, wanted, msgs[0]) is None
    assert fixed_columns(store, msgdefs.ODOMETRY, [*same_length, longer[0]], ros1, wanted, msgs[0]) is None


def test_a_column_that_disagrees_with_rosbags_first_message_is_refused() -> None:
    store = msgdefs.typestore(True)
    raws, msgs = _serialised(store, msgdefs.ODOMETRY, True)
    # The guard: a first message other than what the bytes hold (a layout gone wrong) refuses the columns.
    assert fixed_columns(store, msgdefs.ODOMETRY, raws, True, ["pose.pose.position.x"], msgs[1]) is None


def test_big_endian_cdr_and_sequences_have_no_fixed_layout() -> None:
    store = msgdefs.typestore(False)
    raws, _ = _serialised(store, msgdefs.ODOMETRY, False)
    assert layout(store, msgdefs.ODOMETRY, b"\x00\x00" + raws[0][2:], False) is None
    string = bytes(store.serialize_cdr(store.types[msgdefs.STRING](data="x"), msgdefs.STRING))
    assert layout(store, msgdefs.STRING, string, False) is not None
    points = "sensor_msgs/msg/PointCloud"  # holds sequences of points and channels
    cloud = store.types[points](header=msgs_header(store), points=[], channels=[])
    assert layout(store, points, bytes(store.serialize_cdr(cloud, points)), False) is None


def msgs_header(store: Typestore) -> Any:
    time = store.types["builtin_interfaces/msg/Time"](sec=1, nanosec=2)
    return store.types["std_msgs/msg/Header"](stamp=time, frame_id="f")

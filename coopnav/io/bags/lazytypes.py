"""A bag's typestore made at the cost of what is read from it, not of everything rosbags could do with it.

Opening a bag, rosbags parses every connection's message definition (a PEG
parser, a few milliseconds each), even when four connections carry the same
``Odometry`` text, and the first message it decodes of a type compiles fifteen
functions for it and for each type it nests (CDR and ROS1 serialisers,
deserialisers, converters), of which a read calls one. Measured on a coopnav
bag (its ``Odometry``, ``AcousticRange`` and ``String``), on a loaded machine:
0.03-0.05 s of parsing and 0.06-0.1 s of compiling, paid at every open
whatever the log's length.

:func:`bag_typestore` is rosbags' own store-building step (``AnyReader._open``)
with each distinct definition text parsed once; :class:`LazyTypestore` is
rosbags' ``Typestore`` whose message definitions generate each function the
first time it is called (the sizes, which are plain numbers of the record, are
still computed up front). What the store answers is what rosbags' answers:
the same generator makes each function from the same parse.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

from rosbags.highlevel.anyreader import AnyReaderError
from rosbags.interfaces import Connection, MessageDefinitionFormat, Msgdef
from rosbags.serde.cdr import generate_deserialize_cdr, generate_getsize_cdr, generate_serialize_cdr
from rosbags.serde.ros1 import (
    generate_cdr_to_ros1,
    generate_deserialize_ros1,
    generate_getsize_ros1,
    generate_ros1_to_cdr,
    generate_serialize_ros1,
)
from rosbags.typesys import get_types_from_idl, get_types_from_msg
from rosbags.typesys.base import normalize_fieldname
from rosbags.typesys.store import Typestore
from rosbags.typesys.stores import empty

#: How a bag with several type definitions per connection joins them (rosbags' ROS2 IDL convention).
_IDL_SEPARATOR = "=" * 80 + "\n"


class LazyTypestore(Typestore):
    """rosbags' typestore, each message definition's functions generated when first called."""

    def _first_call(self, typename: str, name: str, make: Callable[[], Any]) -> Any:
        """A stand-in for the ``name`` function of ``typename``: generates it, puts it in place, calls it."""

        def first(*args: Any) -> Any:
            func = make()
            self.cache[typename] = dataclasses.replace(self.cache[typename], **{name: func})
            return func(*args)

        return first

    def get_msgdef(self, typename: str) -> Msgdef[object]:
        """The message definition of a type, as rosbags makes it, its functions generated on first use.

        Args:
            typename: The message type.

        Returns:
            The definition.
        """
        if typename in self.cache:
            return self.cache[typename]
        entries = [(normalize_fieldname(name), desc) for name, desc in self.fielddefs[typename][1]]
        getsize_cdr, size_cdr = generate_getsize_cdr(entries, self)
        getsize_ros1, size_ros1 = generate_getsize_ros1(entries, self)
        makers: dict[str, Callable[[], Any]] = {
            "serialize_cdr_le": lambda: generate_serialize_cdr(entries, self, "le"),
            "serialize_cdr_be": lambda: generate_serialize_cdr(entries, self, "be"),
            "deserialize_cdr_le": lambda: generate_deserialize_cdr(entries, self, "le"),
            "deserialize_cdr_be": lambda: generate_deserialize_cdr(entries, self, "be"),
            "serialize_ros1": lambda: generate_serialize_ros1(entries, self),
            "deserialize_ros1": lambda: generate_deserialize_ros1(entries, self),
            "getsize_ros1_to_cdr": lambda: generate_ros1_to_cdr(entries, typename, self, copy=False),
            "ros1_to_cdr": lambda: generate_ros1_to_cdr(entries, typename, self, copy=True),
            "getsize_cdr_to_ros1": lambda: generate_cdr_to_ros1(entries, typename, self, copy=False),
            "cdr_to_ros1": lambda: generate_cdr_to_ros1(entries, typename, self, copy=True),
        }
        lazy = {name: self._first_call(typename, name, make) for name, make in makers.items()}
        made: Msgdef[object] = Msgdef(
            name=typename, fields=entries, cls=self.types[typename], size_cdr=size_cdr, getsize_cdr=getsize_cdr,
            size_ros1=size_ros1, getsize_ros1=getsize_ros1, **lazy,
        )  # fmt: skip
        self.cache[typename] = made
        return made


def _parse(conn: Connection) -> dict[str, Any]:
    """The types one connection's definition declares (rosbags' parsers)."""
    data = conn.msgdef.data
    if conn.msgdef.format == MessageDefinitionFormat.MSG:
        return dict(get_types_from_msg(data, conn.msgtype))
    out: dict[str, Any] = {}
    if data.startswith(f"{_IDL_SEPARATOR}IDL: "):
        for part in data.split(_IDL_SEPARATOR)[1:]:
            head, idl = part.split("\n", 1)
            if not head.startswith("IDL: "):
                raise AnyReaderError(f"a type definition of {conn.topic} does not start with 'IDL: '")
            out.update(get_types_from_idl(idl))
        return out
    out.update(get_types_from_idl(data))
    return out


def bag_typestore(connections: Sequence[Connection], ros2: bool, fallback: Callable[[], Typestore]) -> LazyTypestore:
    """The typestore of a bag's connections, as rosbags' ``AnyReader`` builds it (module docstring).

    Args:
        connections: Every connection of the bag.
        ros2: A ROS2 bag (its types' hashes are RIHS01, else ROS1 MD5 sums).
        fallback: The store whose types a bag without definitions of its own is read with.

    Returns:
        The store.

    Raises:
        AnyReaderError: If the bag has no definitions and no fallback, or a type's hash is not
            the one its connection gives.
    """
    typs: dict[str, Any] = {}
    digests: dict[str, str] = {}
    definitions = [c for c in connections if c.msgdef.format != MessageDefinitionFormat.NONE]
    parsed: set[tuple[Any, str, str]] = set()
    for conn in definitions:
        key = (conn.msgdef.format, conn.msgdef.data, conn.msgtype)
        if key not in parsed:  # connections of one type and text (one per topic) declare the same types
            parsed.add(key)
            typs.update(_parse(conn))
        if conn.digest:
            digests[conn.msgtype] = conn.digest
    if connections and not definitions:
        typs.update(fallback().fielddefs)
    store = LazyTypestore(empty)  # rosbags' empty store: the built-in Time and Duration
    store.register(typs)
    for msgtype, digest in digests.items():
        have = store.hash_rihs01(msgtype) if ros2 else store.generate_msgdef(msgtype)[1]
        if have != digest:
            raise AnyReaderError(f"Message type {msgtype!r} hash mismatch {have} != {digest}")
    return store

"""Write coopnav records as a ROS bag that appears only when complete.

Layout of a bag coopnav writes (NED throughout, every stamp = the bag time):

* ``/coopnav/<vehicle>/dr``: ``nav_msgs/msg/Odometry``, ``NavSample`` (frame ``odom_ned``);
* ``/coopnav/<vehicle>/truth``: ``nav_msgs/msg/Odometry``, ``GroundTruth`` (frame ``map_ned``);
* ``/coopnav/ranges``: ``ros_acomms_msgs/msg/AcousticRange``, ``RangeMeasurement``;
* ``/coopnav/status``, ``/coopnav/status_request``, ``/coopnav/comms``,
  ``/coopnav/waypoints``, ``/coopnav/estimate``: the ``coopnav_msgs`` types of
  ``StatusReport``, ``StatusRequest``, ``CommsEvent``, ``WaypointCommand``,
  ``RelativeEstimate``;
* ``/coopnav/metadata``: ``std_msgs/msg/String``, the metadata as JSON;
* ``/coopnav/topic_map``: ``std_msgs/msg/String``, this layout as a topic map,
  with the fixed beacons the writer was given (their surveyed positions and sigmas).

Modem ids are given in order of first appearance from 1. Ranges whose noise
differs from the first range's go to ``/coopnav/ranges_2``, ... (the noise is
a property of the topic in the map). The two ``String`` topics are written last,
stamped at the bag's first time. In ROS1 bags every ``Header.seq`` is the
record's index in write order, so a reader can keep that order between records
with the same stamp (rosbag1 indexes per connection and does not).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import sqlite3
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from rosbags.interfaces import Connection
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer

from coopnav.errors import OutputError
from coopnav.io.atomic import output_error
from coopnav.io.bags import msgdefs
from coopnav.io.bags.bagfile import SUFFIXES, BagFormat, ros2_directory
from coopnav.io.bags.beacons import Beacon
from coopnav.io.bags.odometry import DR_FRAME_ID, TRUTH_FRAME_ID, odometry
from coopnav.io.bags.rangetopics import MODEM_ID_MAX, RangeTopic
from coopnav.io.bags.records import acoustic_range, custom_message
from coopnav.io.bags.ros1_odometry import odometry_ros1
from coopnav.io.bags.stamps import to_ns
from coopnav.io.bags.topicmap import TopicMap, VehicleTopics
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

METADATA_TOPIC = "/coopnav/metadata"
TOPIC_MAP_TOPIC = "/coopnav/topic_map"
ROS2_VERSION: Literal[9] = 9  # rosbag2 metadata version (Jazzy); the newest rosbags writes
_TOPICS = {
    msgdefs.STATUS_REPORT: ("status", "/coopnav/status"),
    msgdefs.STATUS_REQUEST: ("requests", "/coopnav/status_request"),
    msgdefs.COMMS_EVENT: ("comms", "/coopnav/comms"),
    msgdefs.WAYPOINT_COMMAND: ("waypoints", "/coopnav/waypoints"),
    msgdefs.RELATIVE_ESTIMATE: ("estimates", "/coopnav/estimate"),
}
_NOT_IN_NAME = re.compile(r"[^A-Za-z0-9_]")


def _ros_name(vehicle: str, taken: set[str]) -> str:
    # A ROS name token is [A-Za-z_][A-Za-z0-9_]*; the topic map keeps the real name.
    name = _NOT_IN_NAME.sub("_", vehicle)
    name = name if name[:1].isalpha() or name[:1] == "_" else f"v{name}"
    base, n = name, 1
    while name in taken:
        n += 1
        name = f"{base}_{n}"
    return name


class BagWriter:
    """Stream records into a ROS bag that appears only when complete.

    Use as a context manager, like :class:`coopnav.io.missionlog.MissionLogWriter`.
    The format comes from the suffix (see :mod:`coopnav.io.bags.bagfile`). The
    bag is written inside a temporary directory beside the destination and
    renamed into place on a clean exit; if the block raises, nothing is left.
    An existing destination is never overwritten.

    Attributes:
        path: The path given.
        bag_path: What appears: the ``.bag`` file, or the ROS2 bag directory.
        format: ``"ros1"``, ``"sqlite3"`` or ``"mcap"``.
        metadata: Free-form, JSON-serialisable metadata, editable until the end.
        beacons: The fixed beacons the bag's topic map carries.
        count: Records written so far.
    """

    def __init__(self, path: str | Path, metadata: Mapping[str, Any], beacons: Iterable[Beacon] = ()) -> None:
        """Open the bag in a temporary directory beside ``path``.

        Args:
            path: ``*.bag``, ``*.db3`` or ``*.mcap``.
            metadata: Initial metadata.
            beacons: Fixed beacons (a log's, :attr:`coopnav.io.log.MissionLog.beacons`), written
                into the embedded topic map so that reading the bag back gives them.

        Raises:
            OutputError: If the suffix names no bag format, the destination
                exists, or its directory cannot be written.
        """
        self.path = Path(path)
        fmt = SUFFIXES.get(self.path.suffix.lower())
        if fmt is None:
            raise OutputError(f"cannot write a bag to {self.path}: use a .bag, .db3 or .mcap name")
        self.format: BagFormat = fmt
        self.bag_path = self.path if fmt == "ros1" else ros2_directory(self.path)
        self._refuse_existing()
        self.metadata: dict[str, Any] = dict(metadata)
        self.beacons = tuple(beacons)
        self.count = 0
        self._ros1 = fmt == "ros1"
        self._store = msgdefs.typestore(self._ros1)
        self._types: dict[str, Any] = self._store.types
        self._connections: dict[str, Connection] = {}
        self._vehicles: dict[str, VehicleTopics] = {}
        self._ros_names: dict[str, str] = {}
        self._modems: dict[str, int] = {}
        self._ranges: dict[float, str] = {}
        self._lists: dict[str, str] = {}
        self._first_ns: int | None = None
        try:
            self.bag_path.parent.mkdir(parents=True, exist_ok=True)
            parent = self.bag_path.parent
            self._stage = Path(tempfile.mkdtemp(prefix=f".{self.bag_path.name}.", suffix=".tmp", dir=parent))
        except OSError as exc:
            raise output_error(self.bag_path, exc) from exc
        staged = self._stage / self.bag_path.name
        try:
            if self._ros1:
                self._writer: Ros1Writer | Ros2Writer = Ros1Writer(staged)
            else:
                plugin = StoragePlugin.SQLITE3 if fmt == "sqlite3" else StoragePlugin.MCAP
                self._writer = Ros2Writer(staged, version=ROS2_VERSION, storage_plugin=plugin)
            with self._storage_errors():
                self._writer.open()
        except BaseException:
            shutil.rmtree(self._stage, ignore_errors=True)
            raise

    @contextlib.contextmanager
    def _storage_errors(self) -> Iterator[None]:
        """SQLite's failures (a full disk, a file-size limit) as the one-line error an OSError becomes."""
        try:
            yield
        except sqlite3.Error as exc:  # the db3 storage reports I/O failures as its own errors, not OSError
            raise self._storage_error(exc) from exc

    def _storage_error(self, exc: sqlite3.Error) -> OutputError:
        return OutputError(
            f"cannot write {self.bag_path}: the database failed ({exc}); check the free space and file-size limit"
        )

    def _refuse_existing(self) -> None:
        if self.bag_path.exists():
            raise OutputError(f"{self.bag_path} exists; coopnav never overwrites a log: remove it or pick another name")

    # --- connections ----------------------------------------------------------------------------

    def _connection(self, topic: str, msgtype: str) -> Connection:
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msgtype, typestore=self._store)
            self._connections[topic] = conn
        return conn

    def _modem(self, name: str) -> int:
        if name not in self._modems:
            if len(self._modems) >= MODEM_ID_MAX:
                raise OutputError(f"cannot give {name!r} a modem id: a bag holds at most {MODEM_ID_MAX} modems")
            self._modems[name] = len(self._modems) + 1
        return self._modems[name]

    def _range_topic(self, sigma_m: float) -> str:
        if sigma_m not in self._ranges:
            n = len(self._ranges) + 1
            self._ranges[sigma_m] = "/coopnav/ranges" if n == 1 else f"/coopnav/ranges_{n}"
        return self._ranges[sigma_m]

    # --- records --------------------------------------------------------------------------------

    def write(self, record: Message) -> None:
        """Append one record.

        Args:
            record: The record.

        Raises:
            OutputError: If a time cannot be stored in a bag (negative, or after 2038).
        """
        seq = self.count
        if isinstance(record, NavSample | GroundTruth):
            ns = to_ns(record.t, f"{type(record).__name__}.t")
            truth = isinstance(record, GroundTruth)
            topic = self._odometry_topic(record.vehicle, "truth" if truth else "dr")
            child = f"{record.vehicle}/base_link_frd"
            if self._ros1:  # the most common record, packed directly (ros1_odometry)
                frame = TRUTH_FRAME_ID if truth else DR_FRAME_ID
                self._put_bytes(topic, msgdefs.ODOMETRY, ns, odometry_ros1(seq, ns, record, frame, child))
                self.count += 1
                return
            msg = odometry(self._types, ns, record, child)
            msgtype = msgdefs.ODOMETRY
        elif isinstance(record, RangeMeasurement):
            ns, msg = acoustic_range(self._types, record, self._modem(record.src), self._modem(record.dst))
            topic, msgtype = self._range_topic(record.sigma_m), msgdefs.ACOUSTIC_RANGE
        else:
            msgtype, ns, msg = custom_message(self._types, record)
            kind, topic = _TOPICS[msgtype]
            self._lists[kind] = topic
        if self._ros1:
            msg.header.seq = seq
        self._put(topic, msgtype, ns, msg)
        self.count += 1

    def _odometry_topic(self, vehicle: str, kind: str) -> str:
        entry = self._vehicles.get(vehicle)
        known: str | None = getattr(entry, kind) if entry is not None else None
        if known is not None:
            return known
        if vehicle not in self._ros_names:
            self._ros_names[vehicle] = _ros_name(vehicle, set(self._ros_names.values()))
        topic = f"/coopnav/{self._ros_names[vehicle]}/{kind}"
        dr = topic if kind == "dr" else (entry.dr if entry else None)
        truth = topic if kind == "truth" else (entry.truth if entry else None)
        self._vehicles[vehicle] = VehicleTopics(vehicle, dr, truth, "ned")
        return topic

    def _put(self, topic: str, msgtype: str, ns: int, msg: Any) -> None:
        data = self._store.serialize_ros1(msg, msgtype) if self._ros1 else self._store.serialize_cdr(msg, msgtype)
        self._put_bytes(topic, msgtype, ns, data)

    def _put_bytes(self, topic: str, msgtype: str, ns: int, data: bytes | memoryview) -> None:
        conn = self._connection(topic, msgtype)
        try:  # not _storage_errors: a context manager a message costs more than the write on a long log
            self._writer.write(conn, ns, data)
        except sqlite3.Error as exc:
            raise self._storage_error(exc) from exc
        self._first_ns = ns if self._first_ns is None else min(self._first_ns, ns)

    def topic_map(self) -> TopicMap:
        """The map of what has been written so far.

        Returns:
            The map (the one embedded in the bag at the end).
        """
        names = {i: name for name, i in self._modems.items()}
        ranges = tuple(RangeTopic(topic, sigma, tuple(sorted(names.items()))) for sigma, topic in self._ranges.items())
        lists: dict[str, Any] = {kind: (topic,) for kind, topic in self._lists.items()}
        return TopicMap(vehicles=tuple(self._vehicles.values()), ranges=ranges, beacons=self.beacons, **lists)

    # --- the end --------------------------------------------------------------------------------

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if exc_type is None:
                self._finish()
            else:
                with contextlib.suppress(Exception):
                    self._writer.abort()
        finally:
            shutil.rmtree(self._stage, ignore_errors=True)

    def _finish(self) -> None:
        ns = self._first_ns or 0
        strings = self._types[msgdefs.STRING]
        try:
            text = json.dumps(self.metadata, separators=(",", ":"), allow_nan=False)
        except (TypeError, ValueError) as exc:
            with contextlib.suppress(Exception):
                self._writer.abort()
            raise OutputError(f"cannot write {self.bag_path}: the metadata is not JSON ({exc})") from None
        self._put(METADATA_TOPIC, msgdefs.STRING, ns, strings(data=text))
        self._put(TOPIC_MAP_TOPIC, msgdefs.STRING, ns, strings(data=self.topic_map().to_toml()))
        with self._storage_errors():
            self._writer.close()
        _move_into_place(self._stage / self.bag_path.name, self.bag_path)


def _move_into_place(staged: Path, dest: Path) -> None:
    """Rename a finished bag into place without ever replacing an existing one."""
    try:
        if staged.is_file():
            # A hard link fails if dest exists, so no check-then-rename race; the
            # staged name goes with the staging directory.
            try:
                os.link(staged, dest)
                return
            except FileExistsError:
                raise
            except OSError:
                pass  # a file system without hard links: fall through to a checked rename
        if dest.exists():
            raise FileExistsError(f"{dest} exists")
        # Renaming a directory onto a non-empty one fails, so a bag directory is never merged into another.
        os.rename(staged, dest)
    except FileExistsError:
        raise OutputError(f"{dest} appeared while it was being written; nothing was overwritten") from None
    except OSError as exc:
        raise output_error(dest, exc) from exc

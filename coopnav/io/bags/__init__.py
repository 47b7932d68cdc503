"""Mission logs as ROS bags: ROS1 ``.bag``, ROS2 sqlite3 (``.db3``) and MCAP (``.mcap``).

* :class:`BagWriter` writes coopnav records into a bag atomically, embedding its
  metadata and the topic map that says how to read it back;
* :func:`read_bag` reads a bag (coopnav's own or a foreign one with a
  :class:`TopicMap`) into time-ordered records with a repair report;
* :func:`coopnav.io.log.read_log` (not here: above this package) takes any
  log, bag or JSONL, through one call and gives the result types this package
  fills in (:class:`coopnav.io.log.MissionLog`, :class:`coopnav.io.log.ReadReport`).

Modules: ``msgdefs`` (the message types), ``stamps`` (times), ``odometry``
(NED/ENU frames), ``navtypes`` (the DR and truth types read, ``DR_TYPES`` and
``TRUTH_TYPES``), ``twist`` (velocity topics integrated into DR), ``records``
(coopnav's own types and ranges), ``topicmap`` (with ``rangetopics``: modems and
per-link noise, and ``beacons``: fixed beacons' surveyed positions),
``bagfile`` (paths, formats, opening), ``writer``, ``reader`` (with ``layout``:
fixed-layout payloads decoded per connection with numpy, ``columns``: whole topics
converted and screened as arrays, ``each``: message by message, and ``assemble``: the
topics into one log and report), ``survey`` and ``suggest`` (a topic map guessed from a
bag's topics).
"""

from __future__ import annotations

from coopnav.io.bags.bagfile import BagError
from coopnav.io.bags.rangetopics import RangeTopic
from coopnav.io.bags.reader import read_bag
from coopnav.io.bags.topicmap import TopicMap, VehicleTopics, load_topic_map, topic_map_from_mapping
from coopnav.io.bags.writer import BagWriter

__all__ = [
    "BagError",
    "BagWriter",
    "RangeTopic",
    "TopicMap",
    "VehicleTopics",
    "load_topic_map",
    "read_bag",
    "topic_map_from_mapping",
]

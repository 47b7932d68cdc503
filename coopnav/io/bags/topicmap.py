"""The topic map: which topics of a bag hold what coopnav needs.

A small TOML file (every key optional except where said)::

    status = ["/fv/lv_status"]            # coopnav_msgs/StatusReport (a string or a list)
    requests = "/coopnav/status_request"  # also: comms, waypoints, estimates

    [vehicles.lv]                         # one table per vehicle, named as coopnav will name it
    dr = "/lv/odom"                       # the vehicle's own DR: any of navtypes.DR_TYPES
    truth = "/lv/ground_truth"            # ground truth: any of navtypes.TRUTH_TYPES
    frame = "auto"                        # "ned", "enu", or "auto" (from header.frame_id)
    dr_from = "pose"                      # or "twist": integrate an Odometry DR's twist

    [[ranges]]                            # ros_acomms_msgs/AcousticRange, one table per topic
    topic = "/fv/acomms/range"
    sigma_m = 2.0                         # required: the modem's one-sigma range noise (m)
    max_range_m = 20000.0                 # longer ranges are rejected as absurd
    modems = {1 = "lv", 2 = "fv", 9 = "bcn1"}  # modem id -> vehicle or beacon name
    link_sigma_m = {"fv~lv" = 1.5}        # optional: a link's own noise (m), before sigma_m
    link_bias = ["fv~lv"]                 # optional: estimate these links' range bias (true: every link)
    link_scale = true                     # optional: a range scale error per link (or a list of links)

    [beacons.bcn1]                        # a fixed beacon (see coopnav.io.bags.beacons)
    north = 120.5                         # m, NED; or frame = "enu" with x (east), y (north), z (up)
    east = -40.0
    depth = 30.0                          # optional
    sigma_m = 0.5                         # optional: the survey's one-sigma (default: exact, 1 mm)

    [truth.lv]                            # ground truth from a TUM file (see coopnav.io.bags.truthfiles)
    tum = "lv_truth.tum"                  # relative to the map's directory; for a vehicle without a truth topic

The reader tells a DR or truth topic's conversion by its message type
(:mod:`coopnav.io.bags.navtypes`: ``Odometry``, ``auv_msgs``/``cola2_msgs``
``NavSts``, ``ds_nav_msgs/NavState``, twists; ``PoseStamped`` and
``PoseWithCovarianceStamped`` for truth), so the map needs no type key.

The map is checked on construction (absolute topic names, one role per topic,
int16 modem ids, a positive noise, links between the topic's modems, beacons
named apart from the vehicles); errors name the key and the fix. A log that
coopnav writes carries its own map, so reading it needs none. The map's
beacons travel with the log read through it (:attr:`coopnav.io.log.MissionLog.topic_map`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from coopnav.errors import ConfigError
from coopnav.io.bags import msgdefs
from coopnav.io.bags.beacons import Beacon, beacons_from_mapping, beacons_toml, links_toml
from coopnav.io.bags.modems import modems_toml
from coopnav.io.bags.navtypes import DR_TYPES, TRUTH_TYPES, DrFrom
from coopnav.io.bags.odometry import FrameChoice
from coopnav.io.bags.rangetopics import RangeTopic, range_topics_from_mapping
from coopnav.io.bags.rangetopics import check_topic as _topic
from coopnav.io.bags.truthfiles import TruthFile, check_truth_files, truth_files_from_mapping, truth_files_toml
from coopnav.io.configfile import from_mapping, load_toml, toml_string

RoleKind = Literal["dr", "truth", "ranges", "status", "requests", "comms", "waypoints", "estimates"]
_LISTS: tuple[RoleKind, ...] = ("status", "requests", "comms", "waypoints", "estimates")
_NAV: tuple[RoleKind, ...] = ("dr", "truth")
KEYS = ("vehicles", "ranges", "beacons", "truth", *_LISTS)
#: The type coopnav writes for each role (a DR or truth topic also reads :data:`ACCEPTED`'s).
MSGTYPES: dict[RoleKind, str] = {
    "dr": msgdefs.ODOMETRY,
    "truth": msgdefs.ODOMETRY,
    "ranges": msgdefs.ACOUSTIC_RANGE,
    "status": msgdefs.STATUS_REPORT,
    "requests": msgdefs.STATUS_REQUEST,
    "comms": msgdefs.COMMS_EVENT,
    "waypoints": msgdefs.WAYPOINT_COMMAND,
    "estimates": msgdefs.RELATIVE_ESTIMATE,
}
#: Every type a role's topic may have, where it is more than the one coopnav writes.
ACCEPTED: dict[RoleKind, tuple[str, ...]] = {"dr": DR_TYPES, "truth": TRUTH_TYPES}


@dataclass(frozen=True, slots=True)
class VehicleTopics:
    """One vehicle's navigation topics.

    Attributes:
        name: The vehicle's coopnav name.
        dr: Its own DR (any of ``navtypes.DR_TYPES``), if logged.
        truth: Its ground truth (any of ``navtypes.TRUTH_TYPES``), if known.
        frame: ``"auto"`` (each message's ``header.frame_id`` decides), or
            ``"ned"`` / ``"enu"`` for every message of both topics (types that
            are NED by definition take only ``"auto"`` or ``"ned"``).
        dr_from: ``"pose"``, or ``"twist"`` to integrate an ``Odometry`` DR
            topic's twist (:mod:`coopnav.io.bags.twist`).
    """

    name: str
    dr: str | None = None
    truth: str | None = None
    frame: FrameChoice = "auto"
    dr_from: DrFrom = "pose"

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("vehicles: a vehicle name is empty; name it as the modems table does")
        if self.dr is None and self.truth is None:
            raise ConfigError("neither 'dr' nor 'truth' is given; give the vehicle at least one topic")
        if self.dr is None and self.dr_from != "pose":
            raise ConfigError(f"vehicles.{self.name}.dr_from={self.dr_from!r} needs a 'dr' topic to integrate")
        for key in ("dr", "truth"):
            if (topic := getattr(self, key)) is not None:
                _topic(key, topic)


@dataclass(frozen=True, slots=True)
class Role:
    """What coopnav reads from one topic.

    Attributes:
        kind: The role.
        msgtype: The message type coopnav writes for it.
        key: Where the map names it (e.g. ``vehicles.lv.dr``).
        vehicle: The vehicle, for ``dr`` and ``truth``.
        accepted: Every type the topic may have (empty: only ``msgtype``).
    """

    kind: RoleKind
    msgtype: str
    key: str
    vehicle: str | None = None
    accepted: tuple[str, ...] = ()

    @property
    def msgtypes(self) -> tuple[str, ...]:
        """Every type the topic may have."""
        return self.accepted or (self.msgtype,)


@dataclass(frozen=True, slots=True)
class TopicMap:
    """Topics to coopnav roles (see the module docstring for the file).

    Attributes:
        vehicles: Each vehicle's navigation topics.
        ranges: Range topics.
        status: ``StatusReport`` topics.
        requests: ``StatusRequest`` topics.
        comms: ``CommsEvent`` topics.
        waypoints: ``WaypointCommand`` topics.
        estimates: ``RelativeEstimate`` topics.
        beacons: Fixed beacons at surveyed positions (:class:`~coopnav.io.bags.beacons.Beacon`).
        truth_files: Vehicles' ground truth from TUM files (:class:`~coopnav.io.bags.truthfiles.TruthFile`).
    """

    vehicles: tuple[VehicleTopics, ...] = ()
    ranges: tuple[RangeTopic, ...] = ()
    status: tuple[str, ...] = ()
    requests: tuple[str, ...] = ()
    comms: tuple[str, ...] = ()
    waypoints: tuple[str, ...] = ()
    estimates: tuple[str, ...] = ()
    beacons: tuple[Beacon, ...] = ()
    truth_files: tuple[TruthFile, ...] = ()

    def __post_init__(self) -> None:
        names = [v.name for v in self.vehicles]
        if len(set(names)) != len(names):
            raise ConfigError("vehicles: a vehicle is named twice; give each one table")
        fixed = [b.name for b in self.beacons]
        if len(set(fixed)) != len(fixed):
            raise ConfigError("beacons: a beacon is named twice; give each one table")
        if both := sorted(set(names) & set(fixed)):
            raise ConfigError(f"{both[0]!r} is both a vehicle and a beacon; a beacon has no DR: rename one")
        for kind in _LISTS:
            for i, topic in enumerate(getattr(self, kind)):
                _topic(f"{kind}[{i}]", topic)
        self.roles()  # one role per topic
        check_truth_files(self.truth_files, {v.name: v.truth for v in self.vehicles})

    def roles(self) -> dict[str, Role]:
        """Every mapped topic and its role.

        Returns:
            Topic to role, in map order.

        Raises:
            ConfigError: If a topic has two roles.
        """
        out: dict[str, Role] = {}

        def add(topic: str, role: Role) -> None:
            if topic in out:
                raise ConfigError(f"{topic!r} is mapped twice ({out[topic].key} and {role.key}); give it one role")
            out[topic] = role

        for v in self.vehicles:
            for kind in _NAV:
                if (topic := getattr(v, kind)) is not None:
                    add(topic, Role(kind, MSGTYPES[kind], f"vehicles.{v.name}.{kind}", v.name, ACCEPTED[kind]))
        for i, r in enumerate(self.ranges):
            add(r.topic, Role("ranges", msgdefs.ACOUSTIC_RANGE, f"ranges[{i}]"))
        for kind in _LISTS:
            for i, topic in enumerate(getattr(self, kind)):
                add(topic, Role(kind, MSGTYPES[kind], f"{kind}[{i}]"))
        return out

    def vehicle(self, name: str) -> VehicleTopics:
        """One vehicle's topics.

        Args:
            name: The vehicle.

        Returns:
            Its entry.
        """
        return next(v for v in self.vehicles if v.name == name)

    def range_topic(self, topic: str) -> RangeTopic:
        """One range topic's entry.

        Args:
            topic: The topic.

        Returns:
            Its entry.
        """
        return next(r for r in self.ranges if r.topic == topic)

    def link_unknowns(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The links whose range bias, and those whose own range scale, the smoother estimates (every table's)."""
        bias = sorted({link for r in self.ranges for link in r.link_bias})
        scale = sorted({link for r in self.ranges for link in r.link_scale})
        return tuple(bias), tuple(scale)

    def to_toml(self) -> str:
        """The map as TOML that :func:`topic_map_from_mapping` reads back to an equal map.

        Returns:
            The text.
        """
        lines = ["# coopnav topic map: which topics hold what (format: coopnav.io.bags.topicmap)"]
        lines += [
            f"{kind} = [{', '.join(map(toml_string, getattr(self, kind)))}]" for kind in _LISTS if getattr(self, kind)
        ]
        for v in self.vehicles:
            lines += ["", f"[vehicles.{toml_string(v.name)}]"]
            lines += [
                f"{key} = {toml_string(getattr(v, key))}" for key in ("dr", "truth") if getattr(v, key) is not None
            ]
            lines.append(f"frame = {toml_string(v.frame)}")
            if v.dr_from != "pose":  # the default stays unwritten, so older readers read the map
                lines.append(f"dr_from = {toml_string(v.dr_from)}")
        for r in self.ranges:
            lines += ["", "[[ranges]]", f"topic = {toml_string(r.topic)}", f"sigma_m = {r.sigma_m!r}"]
            lines += [f"max_range_m = {r.max_range_m!r}", modems_toml(r.names)]
            lines += [links_toml(r.link_sigma_m)] if r.link_sigma_m else []
            lines += [f"{k} = [{', '.join(map(toml_string, getattr(r, k)))}]" for k in ("link_bias", "link_scale")
                      if getattr(r, k)]  # fmt: skip
        lines += beacons_toml(self.beacons)
        lines += truth_files_toml(self.truth_files)
        return "\n".join(lines) + "\n"


def topic_map_from_mapping(data: object, where: str = "topic map", base: Path | None = None) -> TopicMap:
    """Build a topic map from its TOML table.

    Args:
        data: The table.
        where: What it is, for messages (e.g. the file name).
        base: The directory the map's relative file paths (``[truth.NAME] tum``) are taken from
            (``None``: as given).

    Returns:
        The map.

    Raises:
        ConfigError: Naming the key, for an unknown key, a wrong type or a bad value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a table, got {type(data).__name__}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed keys: {', '.join(sorted(KEYS))}")
    rest: dict[str, Any] = {k: [v] if isinstance(v, str) else v for k, v in data.items() if k in _LISTS}
    raw_vehicles = data.get("vehicles", {})
    if not isinstance(raw_vehicles, Mapping):
        raise ConfigError(f'{where}: vehicles must be a table of tables: [vehicles.lv] dr = "/lv/odom"')
    vehicles = tuple(
        from_mapping(VehicleTopics, table, f"{where}: vehicles.{name}", internal={"name": name})
        for name, table in raw_vehicles.items()
    )
    ranges = range_topics_from_mapping(data.get("ranges", []), where)
    beacons = beacons_from_mapping(data.get("beacons", {}), where)
    truth_files = truth_files_from_mapping(data.get("truth", {}), where, base)
    internal = {"vehicles": vehicles, "ranges": ranges, "beacons": beacons, "truth_files": truth_files}
    return from_mapping(TopicMap, rest, where, internal=internal)


def load_topic_map(path: str | Path) -> TopicMap:
    """Read a topic map file (its relative file paths taken from its directory).

    Args:
        path: The TOML file.

    Returns:
        The map.

    Raises:
        ConfigError: If the file cannot be read or the map is invalid.
    """
    return topic_map_from_mapping(load_toml(path, "topic map"), f"topic map {path}", Path(path).parent)

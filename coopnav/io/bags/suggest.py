"""Guess a topic map from a bag's topics, for a user to check and save.

The heuristics, each a guess the map's comments mark:

* Roles come from the message type (:mod:`coopnav.io.bags.navtypes`): a type
  only DR reads (``NavSts``, ``NavState``, a twist) is DR, one only truth reads
  (``PoseStamped``) is truth. For ``Odometry``, which both read, the name decides
  truth against DR: a name part containing ``truth`` or ``ground``, or equal to
  ``gt``, ``vicon``, ``mocap``, ``optitrack`` or ``qualisys`` (motion capture),
  is truth (``/robot1/vicon/odom``); any other (``odom``, ``nav``, ``dr``) is DR.
  A vehicle's DR is a pose type's topic before an integrated twist's.
* Topics are grouped into vehicles by namespace: the vehicle is the first name
  part that is not a generic word (``/auv1/nav/odom`` and ``/auv1/vicon/odom``
  are both ``auv1``'s).
* Range topics get the modem ids seen in their ``src`` and ``dest``, each named
  after the vehicle whose name ends in that number (modem 1 is ``robot1``'s:
  :mod:`coopnav.io.bags.modems`). An id that matches no vehicle is named
  ``modem_<id>`` and its line carries a ``TODO`` saying what is unknown; so is a
  range topic without messages, which shows no ids at all.
* The range noise is a placeholder the user must set (the message has no field for it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from coopnav.io.bags import msgdefs
from coopnav.io.bags.modems import match_modems
from coopnav.io.bags.navtypes import DR_TYPES, INTEGRATED_TYPES, TRUTH_TYPES
from coopnav.io.bags.rangetopics import RangeTopic
from coopnav.io.bags.topicmap import MSGTYPES, TopicMap, VehicleTopics

# Name parts that say what a topic is rather than whose it is.
_GENERIC = frozenset(
    {"coopnav", "odom", "odometry", "nav", "navigation", "state", "pose", "dr", "truth", "gt", "ground_truth",
     "groundtruth", "ekf", "filtered", "local", "global", "sim", "simulation", "robot", "vehicle", "vicon", "mocap",
     "optitrack", "qualisys"}
)  # fmt: skip
# Whole name parts that say a topic is ground truth (motion capture systems included).
_TRUTH_PARTS = frozenset({"gt", "vicon", "mocap", "optitrack", "qualisys"})
# Stands in for the modem's real range noise; the TOML marks it for the user to set.
PLACEHOLDER_SIGMA_M = 1.0
_PLACEHOLDER_IDS = (1, 2)  # when a range topic has no messages to learn ids from
_COMMENTS = {"sigma_m": "a placeholder: set your modem's one-sigma range noise (m)"}
_MATCHED = "ids seen in the bag, each named after the vehicle whose name ends in it: check them"


@dataclass(frozen=True, slots=True)
class Suggestion:
    """A guessed topic map and what could not be placed in it.

    Attributes:
        topic_map: The map (``None`` if no topic has a type coopnav reads).
        notes: Topics with a usable type left out, and why.
        modem_comments: For each range topic of the map, in order, what its ``modems`` line's comment says
            (a ``TODO`` naming the ids left unmatched, if any).
    """

    topic_map: TopicMap | None
    notes: tuple[str, ...]
    modem_comments: tuple[str, ...] = ()

    def to_toml(self) -> str:
        """The suggestion as TOML, with the guesses marked in comments.

        Returns:
            The text (empty if there is no map).
        """
        if self.topic_map is None:
            return ""
        lines = ["# suggested by coopnav inspect: check every line, then pass it with --topics"]
        modem_comments = iter(self.modem_comments)
        for line in self.topic_map.to_toml().splitlines():
            key = line.split(" = ", 1)[0] if " = " in line else ""
            comment = next(modem_comments, _MATCHED) if key == "modems" else _COMMENTS.get(key, "")
            lines.append(f"{line}  # {comment}" if comment else line)
        lines += [f"# {note}" for note in self.notes]
        return "\n".join(lines) + "\n"


def _parts(topic: str) -> list[str]:
    return [p.lower() for p in topic.strip("/").split("/") if p]


def is_truth_topic(topic: str) -> bool:
    """Whether an Odometry topic's name says it is ground truth.

    Args:
        topic: The topic.

    Returns:
        ``True`` for names like ``/auv1/ground_truth/odom``, ``/gt/lv`` or ``/robot1/vicon/odom``.
    """
    return any("truth" in p or "ground" in p or p in _TRUTH_PARTS for p in _parts(topic))


def _role(topic: str, msgtype: str) -> str:
    """``"truth"`` or ``"dr"``: what the type allows, and the name where it allows both."""
    if msgtype not in DR_TYPES:
        return "truth"
    if msgtype not in TRUTH_TYPES:
        return "dr"
    return "truth" if is_truth_topic(topic) else "dr"


def vehicle_of(topic: str, fallback: str) -> str:
    """The vehicle a topic's name belongs to.

    Args:
        topic: The topic.
        fallback: The name to use when no part of the name is a vehicle's.

    Returns:
        The name.
    """
    return next((p for p in topic.strip("/").split("/") if p and p.lower() not in _GENERIC), fallback)


def suggest_topic_map(types: Mapping[str, str], modem_ids: Mapping[str, tuple[int, ...]]) -> Suggestion:
    """Guess a topic map.

    Args:
        types: Topic to message type.
        modem_ids: Range topic to the modem ids seen in it.

    Returns:
        The suggestion.
    """
    vehicles: dict[str, dict[str, str]] = {}
    notes: list[str] = []
    # Pose types first, so that a vehicle's DR is its navigation solution before a twist to integrate.
    for topic, msgtype in sorted(types.items(), key=lambda tt: (tt[1] in INTEGRATED_TYPES, tt[0])):
        if msgtype not in DR_TYPES and msgtype not in TRUTH_TYPES:
            continue
        name = vehicle_of(topic, f"vehicle{len(vehicles) + 1}")
        kind = _role(topic, msgtype)
        entry = vehicles.setdefault(name, {})
        if kind in entry:
            short = msgtype.rsplit("/", 1)[-1]
            notes.append(f"{topic} ({short}) left out: {entry[kind]} is already {name}'s {kind}")
        else:
            entry[kind] = topic
    range_topics = [t for t, ty in sorted(types.items()) if ty == msgdefs.ACOUSTIC_RANGE]
    named = [_name_modems(modem_ids.get(t, ()), list(vehicles)) for t in range_topics]
    ranges = tuple(
        RangeTopic(t, PLACEHOLDER_SIGMA_M, modems) for t, (modems, _) in zip(range_topics, named, strict=True)
    )
    lists: dict[str, Any] = {
        kind: tuple(t for t, ty in sorted(types.items()) if ty == MSGTYPES[kind])
        for kind in ("status", "requests", "comms", "waypoints", "estimates")
    }
    if not vehicles and not ranges and not any(lists.values()):
        return Suggestion(None, tuple(notes))
    tmap = TopicMap(
        vehicles=tuple(VehicleTopics(name, e.get("dr"), e.get("truth")) for name, e in vehicles.items()),
        ranges=ranges,
        **lists,
    )
    return Suggestion(tmap, tuple(notes), tuple(comment for _, comment in named))


def _name_modems(seen: tuple[int, ...], vehicles: list[str]) -> tuple[tuple[tuple[int, str], ...], str]:
    """One range topic's modems table, named by :func:`~coopnav.io.bags.modems.match_modems`, and its comment."""
    if not seen:
        ids = ", ".join(map(str, _PLACEHOLDER_IDS))
        return tuple((i, f"modem_{i}") for i in _PLACEHOLDER_IDS), (
            f"TODO: the topic has no messages, so ids {ids} are placeholders: give each modem id its vehicle's name"
        )
    matched = match_modems(seen, vehicles)
    unmatched = [i for i, name in matched.items() if name is None]
    modems = tuple((i, name or f"modem_{i}") for i, name in matched.items())
    if not unmatched:
        return modems, _MATCHED
    which = ", ".join(f"modem_{i}" for i in unmatched)
    return modems, (
        f"TODO: {which}: no vehicle's name ({', '.join(vehicles) or 'none'}) ends in that id; "
        "rename each after its vehicle, or after the beacon it is"
    )

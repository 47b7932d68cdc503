"""Guess a topic map from a bag's topics, for a user to check and save.

Roles come from the message type; for ``Odometry`` the name decides truth
against DR (a name part containing ``truth`` or ``ground``, or equal to
``gt``, is truth), and the vehicle is the first name part that is not a
generic word (``/auv1/odom`` is ``auv1``). Range topics get the modem ids seen
in them, named ``modem_<id>`` for the user to rename after their vehicles, and
a placeholder range noise the user must set.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from coopnav.io.bags import msgdefs
from coopnav.io.bags.topicmap import MSGTYPES, RangeTopic, TopicMap, VehicleTopics

# Name parts that say what a topic is rather than whose it is.
_GENERIC = frozenset(
    {"coopnav", "odom", "odometry", "nav", "navigation", "state", "pose", "dr", "truth", "gt", "ground_truth",
     "groundtruth", "ekf", "filtered", "local", "global", "sim", "simulation", "robot", "vehicle"}
)  # fmt: skip
# Stands in for the modem's real range noise; the TOML marks it for the user to set.
PLACEHOLDER_SIGMA_M = 1.0
_PLACEHOLDER_IDS = (1, 2)  # when a range topic has no messages to learn ids from
_COMMENTS = {
    "sigma_m": "a placeholder: set your modem's one-sigma range noise (m)",
    "modems": "ids seen in the bag: name each after its vehicle or beacon",
}


@dataclass(frozen=True, slots=True)
class Suggestion:
    """A guessed topic map and what could not be placed in it.

    Attributes:
        topic_map: The map (``None`` if no topic has a type coopnav reads).
        notes: Topics with a usable type left out, and why.
    """

    topic_map: TopicMap | None
    notes: tuple[str, ...]

    def to_toml(self) -> str:
        """The suggestion as TOML, with the guesses marked in comments.

        Returns:
            The text (empty if there is no map).
        """
        if self.topic_map is None:
            return ""
        lines = ["# suggested by coopnav inspect: check every line, then pass it with --topics"]
        for line in self.topic_map.to_toml().splitlines():
            comment = _COMMENTS.get(line.split(" = ", 1)[0], "") if " = " in line else ""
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
        ``True`` for names like ``/auv1/ground_truth/odom`` or ``/gt/lv``.
    """
    return any("truth" in p or "ground" in p or p == "gt" for p in _parts(topic))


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
    for topic, msgtype in sorted(types.items()):
        if msgtype != msgdefs.ODOMETRY:
            continue
        name = vehicle_of(topic, f"vehicle{len(vehicles) + 1}")
        kind = "truth" if is_truth_topic(topic) else "dr"
        entry = vehicles.setdefault(name, {})
        if kind in entry:
            notes.append(f"{topic} (Odometry) left out: {entry[kind]} is already {name}'s {kind}")
        else:
            entry[kind] = topic
    range_topics = [t for t, ty in sorted(types.items()) if ty == msgdefs.ACOUSTIC_RANGE]
    ranges = tuple(
        RangeTopic(t, PLACEHOLDER_SIGMA_M, tuple((i, f"modem_{i}") for i in modem_ids.get(t) or _PLACEHOLDER_IDS))
        for t in range_topics
    )
    lists = {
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
    return Suggestion(tmap, tuple(notes))

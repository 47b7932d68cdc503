"""The topic map's range topics: which modem id is which vehicle or beacon, and each link's noise.

One ``[[ranges]]`` table per topic of ``ros_acomms_msgs/AcousticRange``
messages (the keys are listed in :mod:`coopnav.io.bags.topicmap`, the
``link_sigma_m`` table in :mod:`coopnav.io.bags.beacons`). The message names
its ends by modem id and carries no noise, so the table gives both.

A table can also ask the smoother to estimate range unknowns per link: a bias
(a transponder delay) or a scale error of its own (a sound-speed error on that
path), for the links named or, with ``true``, every link between its modems::

    link_bias = ["bcn1~robot1"]           # or true: every link of this topic
    link_scale = true

They become the fleet graph's ``ranges.bias_links`` and ``ranges.scale_links``
(:meth:`coopnav.io.bags.topicmap.TopicMap.link_unknowns`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from coopnav.errors import ConfigError
from coopnav.io.bags.beacons import check_links, link_key, link_sigmas_from_mapping
from coopnav.io.configfile import from_mapping
from coopnav.io.screen import DEFAULT_MAX_RANGE_M  # the limit the JSONL reader applies too

MODEM_ID_MIN, MODEM_ID_MAX = -(2**15), 2**15 - 1  # AcousticRange.src/dest are int16


def check_topic(where: str, topic: str) -> None:
    """Require an absolute topic name (``where`` names the key, for the message)."""
    if not topic.startswith("/") or len(topic) < 2:
        fix = f"'/{topic}'" if topic else "e.g. '/lv/odom'"
        raise ConfigError(f"{where}={topic!r} is not a topic name; bags store absolute names ({fix})")


@dataclass(frozen=True, slots=True)
class RangeTopic:
    """A topic of ``AcousticRange`` messages.

    Attributes:
        topic: The topic.
        sigma_m: One-sigma range noise (m, > 0): the message has no field for it.
        modems: ``(modem id, coopnav name)`` pairs.
        max_range_m: Ranges longer than this are rejected as absurd (m).
        link_sigma_m: ``(link, sigma)`` pairs: the noise of the ranges between a link's two
            ends (``"a~b"``, modem names sorted; m), overriding ``sigma_m`` for them.
        link_bias: Links whose range bias the smoother estimates (``"a~b"``, sorted).
        link_scale: Links with a range scale error of their own.
    """

    topic: str
    sigma_m: float
    modems: tuple[tuple[int, str], ...] = ()
    max_range_m: float = DEFAULT_MAX_RANGE_M
    link_sigma_m: tuple[tuple[str, float], ...] = ()
    link_bias: tuple[str, ...] = ()
    link_scale: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_topic("topic", self.topic)
        for key in ("sigma_m", "max_range_m"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{key}={value!r} must be a number > 0 (m)")
        if not self.modems:
            raise ConfigError('no modems; name each modem id: modems = {1 = "lv", 2 = "fv"}')
        for ident, name in self.modems:
            if not MODEM_ID_MIN <= ident <= MODEM_ID_MAX:
                raise ConfigError(f"modems: id {ident} is outside int16 [{MODEM_ID_MIN}, {MODEM_ID_MAX}]")
            if not name:
                raise ConfigError(f"modems: id {ident} has an empty name")
        ids = [i for i, _ in self.modems]
        if len(set(ids)) != len(ids):
            raise ConfigError("modems: an id appears twice; give each id one name")
        check_links(self.link_sigma_m, self.names.values())
        for key in ("link_bias", "link_scale"):
            check_links(((link, 1.0) for link in getattr(self, key)), self.names.values(), key)

    @property
    def names(self) -> dict[int, str]:
        """Modem id to name."""
        return dict(self.modems)

    def sigma_between(self, a: str, b: str) -> float:
        """The one-sigma noise of a range between two ends: their link's, else the topic's (m)."""
        return dict(self.link_sigma_m).get(link_key(a, b), self.sigma_m)


def _modems(data: object, where: str) -> tuple[tuple[int, str], ...]:
    if not isinstance(data, Mapping):
        raise ConfigError(f'{where} must be a table of modem ids to names, e.g. modems = {{1 = "lv", 2 = "fv"}}')
    out: list[tuple[int, str]] = []
    for key, name in data.items():
        try:
            ident = int(key)
        except ValueError:
            raise ConfigError(f'{where}: key {key!r} is not a modem id; the keys are ids: {{1 = "lv"}}') from None
        if not isinstance(name, str):
            raise ConfigError(f"{where}.{key}={name!r} must be a vehicle or beacon name (a string)")
        out.append((ident, name))
    return tuple(sorted(out))


def link_list(data: object, where: str, names: Iterable[str]) -> tuple[str, ...]:
    """A ``link_bias`` or ``link_scale`` value: a list of links (either order), or ``true`` for every one.

    Args:
        data: The value.
        where: Its place, for messages.
        names: The topic's modem names (``true`` means every pair of them).

    Returns:
        The links, spelled ``"a~b"`` sorted, in order.

    Raises:
        ConfigError: For a value that is neither a bool nor a list of ``"a~b"`` strings.
    """
    if isinstance(data, bool):
        pairs = itertools.combinations(sorted(set(names)), 2) if data else ()
        return tuple(link_key(a, b) for a, b in pairs)
    if not isinstance(data, list) or not all(isinstance(x, str) for x in data):
        raise ConfigError(f'{where}={data!r}: give true (every link) or links, e.g. ["robot1~robot2"]')
    out = []
    for link in data:
        ends = link.split("~")
        if len(ends) != 2 or not all(ends) or ends[0] == ends[1]:
            raise ConfigError(f'{where}: {link!r} names no link; join two modem names with "~": "robot1~robot2"')
        out.append(link_key(*ends))
    return tuple(sorted(set(out)))


def range_topics_from_mapping(data: object, where: str) -> tuple[RangeTopic, ...]:
    """The ``ranges`` tables of a topic map.

    Args:
        data: One table or an array of them.
        where: The map, for messages.

    Returns:
        One entry per table.

    Raises:
        ConfigError: Naming the key, for a wrong type or a bad value.
    """
    raw_ranges = [data] if isinstance(data, Mapping) else data
    if not isinstance(raw_ranges, list):
        raise ConfigError(f'{where}: ranges must be tables: [[ranges]] topic = "/fv/range"')
    ranges: list[RangeTopic] = []
    for i, table in enumerate(raw_ranges):
        at = f"{where}: ranges[{i}]"
        if not isinstance(table, Mapping):
            raise ConfigError(f"{at} must be a table with topic, sigma_m and modems")
        if "modems" not in table:
            raise ConfigError(f'{at}: missing key \'modems\'; name each modem id: modems = {{1 = "lv", 2 = "fv"}}')
        internal = ("modems", "link_sigma_m", "link_bias", "link_scale")  # parsed here, not by from_mapping
        unknown = sorted(set(table) - {f.name for f in dataclasses.fields(RangeTopic)})
        if unknown:
            allowed = ", ".join(sorted(f.name for f in dataclasses.fields(RangeTopic)))
            raise ConfigError(f"{at}: unknown key {unknown[0]!r}; allowed keys: {allowed}")
        fields = {k: v for k, v in table.items() if k not in internal}
        modems = _modems(table["modems"], f"{at}.modems")
        links = link_sigmas_from_mapping(table.get("link_sigma_m", {}), f"{at}.link_sigma_m")
        names = [n for _, n in modems]
        unknowns = {k: link_list(table.get(k, False), f"{at}.{k}", names) for k in ("link_bias", "link_scale")}
        internal_values = {"modems": modems, "link_sigma_m": links, **unknowns}
        ranges.append(from_mapping(RangeTopic, fields, at, internal=internal_values))
    return tuple(ranges)

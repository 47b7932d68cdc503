"""The topic map's range topics: which modem id is which vehicle or beacon, and each link's noise.

One ``[[ranges]]`` table per topic of ``ros_acomms_msgs/AcousticRange``
messages (the keys are listed in :mod:`coopnav.io.bags.topicmap`, the
``link_sigma_m`` table in :mod:`coopnav.io.bags.beacons`). The message names
its ends by modem id and carries no noise, so the table gives both.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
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
    """

    topic: str
    sigma_m: float
    modems: tuple[tuple[int, str], ...] = ()
    max_range_m: float = DEFAULT_MAX_RANGE_M
    link_sigma_m: tuple[tuple[str, float], ...] = ()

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
        internal = ("modems", "link_sigma_m")  # parsed here, not by from_mapping, which would not list them
        unknown = sorted(set(table) - {f.name for f in dataclasses.fields(RangeTopic)})
        if unknown:
            allowed = ", ".join(sorted(f.name for f in dataclasses.fields(RangeTopic)))
            raise ConfigError(f"{at}: unknown key {unknown[0]!r}; allowed keys: {allowed}")
        fields = {k: v for k, v in table.items() if k not in internal}
        modems = _modems(table["modems"], f"{at}.modems")
        links = link_sigmas_from_mapping(table.get("link_sigma_m", {}), f"{at}.link_sigma_m")
        ranges.append(from_mapping(RangeTopic, fields, at, internal={"modems": modems, "link_sigma_m": links}))
    return tuple(ranges)

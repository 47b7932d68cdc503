"""Modem ids to vehicle names: the guess ``coopnav inspect`` makes and the fix an error proposes.

A range message names its ends by modem id (``src``, ``dest``); the topic map's
``modems`` table names each id after a vehicle or beacon. Multi-robot logs
recorded elsewhere usually number their modems as they number their robots
(``robot1`` carries modem 1), so an id is matched to the one vehicle whose name
ends in that number, read as an integer (``auv01`` is 1). An id no vehicle's
name carries, or one two names carry (``robot1`` and ``boat1``), stays
unmatched: a fixed beacon, or a numbering the names do not show, which only
the user can say.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

from coopnav.io.configfile import toml_string

_TRAILING_NUMBER = re.compile(r"(\d+)$")


def name_number(name: str) -> int | None:
    """The number a vehicle's name ends in.

    Args:
        name: The vehicle's name.

    Returns:
        The number (``robot12`` gives 12, ``auv01`` gives 1), ``None`` if the name ends otherwise.
    """
    found = _TRAILING_NUMBER.search(name)
    return int(found.group(1)) if found else None


def match_modems(ids: Iterable[int], vehicles: Iterable[str]) -> dict[int, str | None]:
    """Each modem id's vehicle, by the number its name ends in.

    Args:
        ids: The modem ids seen.
        vehicles: The vehicles' names.

    Returns:
        Id to vehicle, in id order; ``None`` for an id no name (or more than one) carries.
    """
    carriers: dict[int, list[str]] = {}
    for name in vehicles:
        number = name_number(name)
        if number is not None:
            carriers.setdefault(number, []).append(name)
    return {i: names[0] if len(names := carriers.get(i, [])) == 1 else None for i in sorted(set(ids))}


def modems_toml(modems: Mapping[int, str]) -> str:
    """A ``modems`` table as the topic map writes it inline (``TopicMap.to_toml`` writes it so).

    Args:
        modems: Id to name, in the order to write them.

    Returns:
        E.g. ``modems = {1 = "robot1", 2 = "robot2"}``.
    """
    return "modems = {" + ", ".join(f"{i} = {toml_string(n)}" for i, n in modems.items()) + "}"

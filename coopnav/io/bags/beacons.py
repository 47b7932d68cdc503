"""The topic map's fixed beacons and per-link range noise.

A beacon is a modem that does not move: a ``[[ranges]]`` table's ``modems``
names its id, and a ``[beacons.NAME]`` table says where it is::

    [beacons.bcn1]                 # the name the modems table gives the beacon's id
    north = 120.5                  # m, in the map's NED frame (the frame the truth is in)
    east = -40.0
    depth = 30.0                   # optional (m, down; without it the beacon is at depth 0)
    sigma_m = 0.5                  # optional: the survey's one-sigma (m, each horizontal axis)

    [beacons.bcn2]                 # a survey given in ENU (REP-103, as a bag's poses are):
    frame = "enu"                  # then x is east, y north and z up (optional; depth = -z)
    x = -40.0
    y = 120.5
    z = -30.0

Without ``sigma_m`` the position is taken as exact: it defines the frame, held
by a prior of :data:`DEFAULT_SURVEY_SIGMA_M`. Whatever frame it was given in, a
beacon is kept (and written back) in NED.

A ``[[ranges]]`` table's ``link_sigma_m`` gives the noise of the ranges between
two ends, overriding the topic's ``sigma_m`` for them; each key names two of
its modems' names joined by ``~`` (either order)::

    link_sigma_m = {"robot1~robot2" = 0.03, "bcn1~robot1" = 0.15}
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from coopnav import limits, validate
from coopnav.errors import ConfigError
from coopnav.io.configfile import toml_string

#: A surveyed position's default one-sigma (m): 1 mm, the fleet graph's own default for a
#: beacon. With no survey error given the beacon is taken as exact (it defines the frame);
#: 1 mm is an order below the best acoustic range noise (a few cm) so the beacon is held
#: fixed, yet the prior's information (1e6 m^-2) keeps the solver well conditioned.
DEFAULT_SURVEY_SIGMA_M = 1e-3
#: The separator of a link's two ends, as the fleet graph spells a link (``"a~b"``, names sorted).
LINK_SEPARATOR = "~"
_NED_KEYS = ("north", "east", "depth")
_ENU_KEYS = ("x", "y", "z")
_FRAMES = ("ned", "enu")


def link_key(a: str, b: str) -> str:
    """The name of the link between two ends, whichever ranged to whichever.

    Spelled as ``coopnav.estimators.graph.factors.link_name`` spells it (not imported:
    that package loads the solver, which reading a map does not need).

    Args:
        a: One end.
        b: The other.

    Returns:
        ``"a~b"`` with the names sorted.
    """
    first, second = sorted((a, b))
    return f"{first}{LINK_SEPARATOR}{second}"


@dataclass(frozen=True, slots=True)
class Beacon:
    """A fixed modem at a surveyed position (NED).

    Attributes:
        name: Its name, as a ``modems`` table gives it.
        north: North (m).
        east: East (m).
        depth: Depth (m, down); ``None`` when the survey gives only the horizontal position.
        sigma_m: The survey's one-sigma on each horizontal axis (m).
    """

    name: str
    north: float
    east: float
    depth: float | None = None
    sigma_m: float = DEFAULT_SURVEY_SIGMA_M

    def __post_init__(self) -> None:
        at = f"beacons.{self.name}"
        if not self.name:
            raise ConfigError("beacons: a beacon name is empty; name it as the modems table does")
        validate.magnitude_at_most(f"{at}.north", self.north, limits.DISTANCE_M, "m")
        validate.magnitude_at_most(f"{at}.east", self.east, limits.DISTANCE_M, "m")
        if self.depth is not None:
            validate.magnitude_at_most(f"{at}.depth", self.depth, limits.DEPTH_M, "m")
        validate.positive(f"{at}.sigma_m", self.sigma_m, "m", limits.DISTANCE_M)

    @property
    def position(self) -> tuple[float, ...]:
        """``(north, east)``, or ``(north, east, depth)`` when the depth is known (m)."""
        return (self.north, self.east) if self.depth is None else (self.north, self.east, self.depth)


def _number(table: Mapping[str, object], key: str, where: str) -> float | None:
    value = table.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}.{key}={value!r} must be a number (m)")
    return float(value)


def _beacon(name: str, table: object, where: str) -> Beacon:
    at = f"{where}: beacons.{name}"
    if not isinstance(table, Mapping):
        raise ConfigError(f"{at} must be a table: [beacons.{name}] north = 120.5 east = -40.0")
    frame = table.get("frame", "ned")
    if frame not in _FRAMES:
        raise ConfigError(f"{at}.frame={frame!r}: choose 'ned' (north, east, depth) or 'enu' (x, y, z)")
    keys = _NED_KEYS if frame == "ned" else _ENU_KEYS
    allowed = {"frame", "sigma_m", *keys}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(
            f"{at}: unknown key {unknown[0]!r}; a frame = {frame!r} beacon has {', '.join(sorted(allowed))}"
        )
    first, second, vertical = (_number(table, key, at) for key in keys)
    if first is None or second is None:
        raise ConfigError(f"{at}: give both {keys[0]!r} and {keys[1]!r} (m)")
    sigma = _number(table, "sigma_m", at)
    extra = {} if sigma is None else {"sigma_m": sigma}
    if frame == "ned":
        return _built(at, name, first, second, vertical, extra)
    # ENU to NED: x is east, y north, z up.
    return _built(at, name, second, first, None if vertical is None else -vertical, extra)


def _built(at: str, name: str, north: float, east: float, depth: float | None, extra: dict[str, float]) -> Beacon:
    try:
        return Beacon(name, north, east, depth, **extra)
    except ConfigError as exc:
        raise ConfigError(f"{at}: {exc}") from None


def beacons_from_mapping(data: object, where: str) -> tuple[Beacon, ...]:
    """The ``beacons`` table of a topic map.

    Args:
        data: The table (beacon name -> its table).
        where: The map, for messages.

    Returns:
        The beacons, in the table's order.

    Raises:
        ConfigError: Naming the key, for a wrong type, a missing coordinate or a bad value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: beacons must be a table of tables: [beacons.bcn1] north = 120.5 east = -40.0")
    return tuple(_beacon(str(name), table, where) for name, table in data.items())


def beacons_toml(beacons: Iterable[Beacon]) -> list[str]:
    """The beacons' tables as the topic map writes them (NED; the default sigma stays unwritten).

    Args:
        beacons: The beacons.

    Returns:
        The lines, each table after a blank line.
    """
    lines: list[str] = []
    for b in beacons:
        lines += ["", f"[beacons.{toml_string(b.name)}]", f"north = {b.north!r}", f"east = {b.east!r}"]
        if b.depth is not None:
            lines.append(f"depth = {b.depth!r}")
        if b.sigma_m != DEFAULT_SURVEY_SIGMA_M:
            lines.append(f"sigma_m = {b.sigma_m!r}")
    return lines


def beacons_mapping(beacons: Iterable[Beacon]) -> dict[str, dict[str, float]]:
    """The beacons as the table :func:`beacons_from_mapping` reads back to equal beacons (NED, sigma given).

    What a JSONL mission log's header carries (:mod:`coopnav.io.missionlog`).

    Args:
        beacons: The beacons.

    Returns:
        Name -> ``{"north", "east", "depth" (if known), "sigma_m"}``, in the beacons' order.
    """
    out: dict[str, dict[str, float]] = {}
    for b in beacons:
        table = {"north": b.north, "east": b.east} | ({} if b.depth is None else {"depth": b.depth})
        out[b.name] = table | {"sigma_m": b.sigma_m}
    return out


def link_sigmas_from_mapping(data: object, where: str) -> tuple[tuple[str, float], ...]:
    """A ``link_sigma_m`` table: each link's range noise, links named ``"a~b"`` (sorted here).

    The ends are checked against the modems later, by :func:`check_links`.

    Args:
        data: The table (link -> one-sigma, m).
        where: The table's place, for messages.

    Returns:
        ``(link, sigma)`` pairs, links spelled by :func:`link_key`, sorted.

    Raises:
        ConfigError: For a table of the wrong shape, a badly named or repeated link, or a
            sigma that is not a positive number.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f'{where} must be a table of links to sigmas, e.g. link_sigma_m = {{"a~b" = 0.03}}')
    out: dict[str, float] = {}
    for link, sigma in data.items():
        ends = str(link).split(LINK_SEPARATOR)
        if len(ends) != 2 or not all(ends) or ends[0] == ends[1]:
            raise ConfigError(f'{where}: {link!r} names no link; join two modem names with "~": "robot1~robot2"')
        if isinstance(sigma, bool) or not isinstance(sigma, int | float):
            raise ConfigError(f"{where}.{link}={sigma!r} must be a number > 0 (m)")
        key = link_key(*ends)
        if key in out:
            raise ConfigError(f"{where}: the link {key!r} is given twice (in both orders); give it once")
        out[key] = validate.positive(f"{where}.{link}", sigma, "m", limits.DISTANCE_M)
    return tuple(sorted(out.items()))


def check_links(links: Iterable[tuple[str, float]], names: Iterable[str], key: str = "link_sigma_m") -> None:
    """Require every link's two ends to be names of the topic's modems.

    Args:
        links: ``(link, sigma)`` pairs.
        names: The modems' names.
        key: The table's key, for messages.

    Raises:
        ConfigError: Naming the link, the unknown end and the names there are.
    """
    known = sorted(set(names))
    for link, sigma in links:
        validate.positive(f"{key}.{link}", sigma, "m", limits.DISTANCE_M)
        ends = link.split(LINK_SEPARATOR)
        if len(ends) != 2 or link_key(*ends) != link:
            raise ConfigError(f"{key}: {link!r} is not a link; spell it {LINK_SEPARATOR!r}-joined and sorted")
        for end in ends:
            if end not in known:
                raise ConfigError(
                    f"{key}: {link!r} names {end!r}, which is no modem of this topic; "
                    f"use the modems' names: {', '.join(known)}"
                )


def links_toml(links: Iterable[tuple[str, float]]) -> str:
    """A ``link_sigma_m`` table as the topic map writes it inline.

    Args:
        links: ``(link, sigma)`` pairs.

    Returns:
        E.g. ``link_sigma_m = {"robot1~robot2" = 0.03}``.
    """
    return "link_sigma_m = {" + ", ".join(f"{toml_string(k)} = {s!r}" for k, s in links) + "}"

"""Why a log gives no ranges between the pair ``coopnav smooth`` runs on, and the exact fix.

The usual cause, on a bag recorded elsewhere, is the topic map's ``modems``
table: the ids name no vehicle with DR (``modem_1`` where ``robot1`` was
meant), or the bag's ranges carry ids the table leaves out (so every range was
rejected as ``unknown_modem``). The check reads the ids the bag's range topics
really hold, whatever the map names them, and proposes the table that names
each id after the vehicle whose name ends in it
(:func:`coopnav.io.bags.modems.match_modems`); otherwise it says which pairs
the log does range between, for ``--lv``/``--fv``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence

from coopnav.errors import ConfigError
from coopnav.estimators.protocol import Pair
from coopnav.io.bags.modems import match_modems, modems_toml
from coopnav.io.bags.rangetopics import RangeTopic
from coopnav.io.bags.survey import read_modem_ids
from coopnav.io.configfile import toml_string
from coopnav.io.log import MissionLog
from coopnav.messages import NavSample, RangeMeasurement

#: Pairs with ranges an error lists before it says how many more there are (one readable line).
_LINKS_SHOWN = 6


def range_links(log: MissionLog) -> Counter[tuple[str, str]]:
    """The ranges of a log, counted by pair (names in sorted order).

    Args:
        log: The log.

    Returns:
        ``(a, b)`` with ``a < b`` to the number of ranges between them.
    """
    return Counter(_link(r.src, r.dst) for r in log.of_type(RangeMeasurement))


def _link(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def link_followers(log: MissionLog) -> dict[tuple[str, str], str]:
    """Which end of each ranged pair is the follower: the one that initiated most of its ranges.

    The FV measures the range to the LV (it sends the request), so the initiator is the
    follower; on a tie the pair's second name is taken, so the answer never depends on order.

    Args:
        log: The log.

    Returns:
        ``(a, b)`` with ``a < b`` (as :func:`range_links` keys them) to ``a`` or ``b``.
    """
    initiated = Counter((_link(r.src, r.dst), r.src) for r in log.of_type(RangeMeasurement))
    return {(a, b): a if initiated[(a, b), a] > initiated[(a, b), b] else b for a, b in {pair for pair, _ in initiated}}


def vehicles_with_dr(log: MissionLog) -> list[str]:
    """The vehicles whose own DR the log holds.

    Args:
        log: The log.

    Returns:
        Their names, sorted.
    """
    return sorted({r.vehicle for r in log.of_type(NavSample)})


def links_text(links: Counter[tuple[str, str]]) -> str:
    """The pairs a log ranges between, most ranges first, for a message.

    Args:
        links: As :func:`range_links` counts them.

    Returns:
        E.g. ``robot1-robot2 (12), robot2-robot3 (9)``, or ``none``.
    """
    ranked = sorted(links.items(), key=lambda item: (-item[1], item[0]))
    shown = [f"{a}-{b} ({n})" for (a, b), n in ranked[:_LINKS_SHOWN]]
    more = len(ranked) - _LINKS_SHOWN
    return ", ".join(shown + ([f"{more} more"] if more > 0 else [])) or "none"


def pair_flags(
    links: Counter[tuple[str, str]],
    followers: Mapping[tuple[str, str], str],
    with_dr: Sequence[str],
    lv: str | None = None,
    fv: str | None = None,
) -> str:
    """The missing ``--lv``/``--fv`` flags, from the pair with the most ranges that fits the ones given.

    Within a pair the suggestion makes the end that initiated most ranges the follower.

    Args:
        links: As :func:`range_links` counts them.
        followers: As :func:`link_followers` finds them.
        with_dr: The vehicles with DR (the FV needs its own; the LV is taken from them too).
        lv: The leader, if given.
        fv: The follower, if given.

    Returns:
        E.g. ``--lv robot1 --fv robot2`` (only the flags not given), with ``NAME`` for a
        vehicle no pair with ranges suggests.
    """
    ranked = [pair for pair, _ in sorted(links.items(), key=lambda item: (-item[1], item[0]))]
    # (leader, follower) candidates: each ranged pair the way its ranges point first, then reversed.
    directed = [(y, x) if followers.get((x, y)) == x else (x, y) for x, y in ranked]
    ordered = [(a, b) for x, y in directed for a, b in ((x, y), (y, x)) if a in with_dr and b in with_dr]
    ordered += [(a, b) for a in with_dr for b in with_dr if a != b]
    fits = [(a, b) for a, b in ordered if lv in (None, a) and fv in (None, b)]
    pick_lv, pick_fv = fits[0] if fits else ("NAME", "NAME")
    flags = ([] if lv is not None else [f"--lv {pick_lv}"]) + ([] if fv is not None else [f"--fv {pick_fv}"])
    return " ".join(flags)


def check_pair_ranges(log: MissionLog, pair: Pair, where: str) -> None:
    """Require ranges between the pair, else say what the log holds and what to change.

    Args:
        log: The log, as read.
        pair: The pair to smooth.
        where: The topic map's name, for messages (e.g. ``topic map map.toml``).

    Raises:
        ConfigError: If the log has no range between the pair: naming the modem ids its
            range topics hold and the vehicles, with the ``modems`` table or the flags to give
            (or saying that it has no ranges at all).
    """
    links = range_links(log)
    if links[_link(pair.lv, pair.fv)]:
        return
    head = f"no usable range between {pair.fv!r} and {pair.lv!r} in the log"
    with_dr = vehicles_with_dr(log)
    if log.topic_map is not None and log.topic_map.ranges:
        seen = read_modem_ids(log.path, [r.topic for r in log.topic_map.ranges])
        for entry in log.topic_map.ranges:
            fix = _modems_fix(entry, seen.get(entry.topic, ()), with_dr, pair, where)
            if fix is not None:
                raise ConfigError(f"{head}: {fix}")
    if not links:
        raise ConfigError(f"{log.path}: the log has no ranges; nothing to smooth")
    vehicles = ", ".join(with_dr) or "none"
    raise ConfigError(
        f"{head}: its ranges are between {links_text(links)} (vehicles with DR: {vehicles}); "
        f"give a pair with ranges, e.g. {pair_flags(links, link_followers(log), with_dr)}"
    )


def _modems_fix(entry: RangeTopic, seen: Sequence[int], with_dr: Sequence[str], pair: Pair, where: str) -> str | None:
    """What is wrong with one range topic's ``modems`` table and the table to give, if that is the fault."""
    mapped = entry.names
    ids_in_bag = seen or tuple(mapped)  # ids the bag does not hold are no matter for this log
    matched = match_modems(ids_in_bag, with_dr)
    # Keep what the map says unless a vehicle's number says otherwise: beacons keep their names.
    proposal = {i: matched.get(i) or mapped.get(i) or f"NAME{i}" for i in sorted(ids_in_bag)}
    agrees = all(mapped.get(i) == name for i, name in proposal.items())
    if agrees or not {pair.lv, pair.fv} <= set(proposal.values()):
        return None
    ids = ", ".join(map(str, seen)) or "none"
    names = ", ".join(f"{i} = {toml_string(n)}" for i, n in sorted(mapped.items()))
    vehicles = ", ".join(with_dr) or "none"
    unnamed = [i for i in seen if i not in mapped]
    if unnamed:
        found = f"the modems table of {where} leaves out ids {', '.join(map(str, unnamed))} (it names {names})"
    else:
        found = f"which the modems table of {where} names {names}, not after the vehicles with DR ({vehicles})"
    return (
        f"the ranges on {entry.topic} are between modem ids {ids}{', and' if unnamed else ','} {found}; "
        f"set {modems_toml(proposal)} in its [[ranges]] table for {entry.topic!r}"
    )

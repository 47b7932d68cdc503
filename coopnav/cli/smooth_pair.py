"""The pair ``coopnav smooth`` smooths: as the flags name it, else as the log tells it."""

from __future__ import annotations

from collections.abc import Sequence

from coopnav.cli.pair_check import (
    link_followers,
    links_text,
    pair_flags,
    range_links,
    vehicles_with_dr,
)
from coopnav.errors import ConfigError
from coopnav.estimators.protocol import Pair
from coopnav.io.log import MissionLog
from coopnav.messages import StatusReport


def find_pair(log: MissionLog, lv: str | None, fv: str | None) -> Pair:
    """The two vehicles: as given, else the status reports' sender and the other vehicle with DR.

    A log without status reports names its leader in the simulator's scenario
    (``metadata["scenario"]["vehicle"]``, role ``"leader"``), if it has one.

    Args:
        log: The log.
        lv: The leader, if given.
        fv: The follower, if given.

    Returns:
        The pair.

    Raises:
        ConfigError: If a flag names a vehicle without DR in the log, or the log
            does not say and the flags are missing.
    """
    with_dr = vehicles_with_dr(log)
    reporting = sorted({r.vehicle for r in log.records if isinstance(r, StatusReport)})
    # The FV's own DR is what every estimator runs on; the LV may be known by its reports alone.
    for flag, name, found in (("--lv", lv, sorted({*with_dr, *reporting})), ("--fv", fv, with_dr)):
        if name is not None and name not in found:
            raise ConfigError(
                f"{flag} {name!r} is not a vehicle in the log (vehicles {'with DR' if flag == '--fv' else 'found'}: "
                f"{', '.join(found) or 'none'}); give {flag} one of them"
            )
    if lv is None:
        senders = reporting
        if not senders:  # no status reports: the simulator's scenario names its leader
            senders = _scenario_leaders(log)
        if len(senders) != 1:
            links = range_links(log)
            flags = pair_flags(links, link_followers(log), with_dr, fv=fv)
            raise ConfigError(f"cannot tell the leader from the log: {_leader_evidence(reporting, senders)}; "
                              f"vehicles with DR: {', '.join(with_dr) or 'none'}; ranges between "
                              f"{links_text(links)}; give {flags}")  # fmt: skip
        lv = senders[0]
    if fv is None:
        others = [v for v in with_dr if v != lv]
        if len(others) != 1:
            links = range_links(log)
            raise ConfigError(f"cannot tell the follower from the log: vehicles with DR other than {lv!r}: "
                              f"{', '.join(others) or 'none'}; ranges between {links_text(links)}; "
                              f"give {pair_flags(links, link_followers(log), with_dr, lv=lv)}")  # fmt: skip
        fv = others[0]
    return Pair(fv=fv, lv=lv)


def _leader_evidence(reporting: Sequence[str], senders: Sequence[str]) -> str:
    """What the log says of its leader (``senders``: the reporting vehicles, else the scenario's leaders)."""
    if reporting:
        return f"status reports come from {', '.join(reporting)}"
    if senders:
        return f"no status reports, and the scenario names leaders {', '.join(senders)}"
    return "no status reports name it"


def _scenario_leaders(log: MissionLog) -> list[str]:
    scenario = log.metadata.get("scenario")
    vehicles = scenario.get("vehicle") if isinstance(scenario, dict) else None
    if not isinstance(vehicles, list):
        return []
    return sorted({str(v["name"]) for v in vehicles if isinstance(v, dict) and v.get("role") == "leader"})

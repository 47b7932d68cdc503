"""Scheduled TWTT ranging between any pairs of vehicles: a round-robin TDMA plan on the shared channel.

A scenario's ``[[ranging]]`` tables each make one vehicle ping a list of
others in turn, one ping every ``period_s``::

    [[ranging]]
    vehicle = "auv1"
    targets = ["auv2", "auv3"]   # default: every other vehicle, in scenario order
    period_s = 24.0              # default: (number of ranging vehicles) x slot
    offset_s = 0.0               # default: the entry's slot in the frame

The channel is half-duplex and shared by the whole fleet, so one ranging cycle
holds it for everyone. The worst-case cycle is the slot: the ping, the
transponder's turnaround and the reply, with both travel times at the modem's
``max_range_m`` (nothing farther is heard), and never less than the modem's
``ranging_cycle_s``. The defaults make a TDMA frame of one slot per ranging
vehicle: entry ``k`` first pings at ``k`` slots and then once per frame, so no
ping ever waits behind another. Periods the channel cannot carry (the
vehicles' slots adding up to more than all of the air time) are refused at
load; other traffic (status requests and reports) is not scheduled here and
queues behind the pings in the channel's FIFO.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from coopnav import validate
from coopnav.errors import ConfigError
from sim.modem import ModemConfig

#: Schedule times are sums of float periods; a step time within this of a ping time is that time.
_TIME_EPS_S = 1e-9


@dataclass(frozen=True, slots=True)
class RangingConfig:
    """One vehicle's scheduled ranging (a ``[[ranging]]`` table).

    Attributes:
        vehicle: The pinging vehicle (it receives the ranges).
        targets: The vehicles it pings, in turn; empty: every other vehicle, in
            scenario order.
        period_s: Time between its pings; ``None``: one TDMA frame (the number of
            ranging vehicles times :func:`slot_s`).
        offset_s: Time of its first ping; ``None``: its slot in the frame (its
            entry's index times :func:`slot_s`).
    """

    vehicle: str
    targets: tuple[str, ...] = ()
    period_s: float | None = None
    offset_s: float | None = None

    def __post_init__(self) -> None:
        if not self.vehicle:
            raise ConfigError("vehicle is empty; name the vehicle that pings")
        if self.period_s is not None:
            validate.positive("period_s", self.period_s, "s")
        if self.offset_s is not None:
            validate.non_negative("offset_s", self.offset_s, "s")


@dataclass(frozen=True, slots=True)
class RangingPlan:
    """A ranging entry with its defaults resolved.

    Attributes:
        vehicle: The pinging vehicle.
        targets: The vehicles it pings, in turn (at least one).
        period_s: Time between its pings.
        offset_s: Time of its first ping.
    """

    vehicle: str
    targets: tuple[str, ...]
    period_s: float
    offset_s: float

    def pings_by(self, t: float) -> int:
        """How many pings are due at or before ``t``."""
        if t + _TIME_EPS_S < self.offset_s:
            return 0
        return math.floor((t - self.offset_s + _TIME_EPS_S) / self.period_s) + 1


def slot_s(modem: ModemConfig) -> float:
    """The longest a ranging cycle can hold the channel: ping, turnaround, reply at the maximum range.

    Args:
        modem: The channel's parameters.

    Returns:
        The slot (s).
    """
    travel = modem.max_range_m / modem.sound_speed_mps
    return max(modem.ranging_cycle_s, 2.0 * (modem.ping_duration_s + travel) + modem.turnaround_s)


def resolve(entries: Sequence[RangingConfig], modem: ModemConfig, vehicles: Sequence[str]) -> tuple[RangingPlan, ...]:
    """Check the ranging tables against the fleet and the channel and fill in their defaults.

    Args:
        entries: The ``[[ranging]]`` tables.
        modem: The channel.
        vehicles: Every vehicle's name, in scenario order.

    Returns:
        One plan per entry.

    Raises:
        ConfigError: On an unknown or repeated vehicle, a vehicle pinging itself, or
            periods the channel's air time cannot carry.
    """
    known = set(vehicles)
    slot = slot_s(modem)
    plans: list[RangingPlan] = []
    seen: set[str] = set()
    for i, e in enumerate(entries):
        where = f"ranging[{i}]"
        if e.vehicle not in known:
            raise ConfigError(f"{where}: unknown vehicle {e.vehicle!r}; known: {sorted(known)}")
        if e.vehicle in seen:
            raise ConfigError(f"{where}: vehicle {e.vehicle!r} has two [[ranging]] tables; list all its targets in one")
        seen.add(e.vehicle)
        targets = e.targets or tuple(v for v in vehicles if v != e.vehicle)
        for dst in targets:
            if dst not in known:
                raise ConfigError(f"{where}.targets: unknown vehicle {dst!r}; known: {sorted(known)}")
            if dst == e.vehicle:
                raise ConfigError(f"{where}.targets: {e.vehicle!r} cannot range to itself")
        if not targets:
            raise ConfigError(f"{where}: {e.vehicle!r} has no other vehicle to range to")
        period = e.period_s if e.period_s is not None else len(entries) * slot
        offset = e.offset_s if e.offset_s is not None else i * slot
        plans.append(RangingPlan(e.vehicle, targets, period, offset))
    # Each pinger holds the channel for up to one slot per period: together at most all of the air time.
    load = sum(slot / p.period_s for p in plans)
    if load > 1.0 + _TIME_EPS_S:
        shortest = len(plans) * slot
        raise ConfigError(
            f"ranging: period_s too short for the channel: {len(plans)} vehicles pinging need "
            f"{100.0 * load:.0f} % of its air time (a ranging slot is {slot:g} s at max_range_m="
            f"{modem.max_range_m:g} m); give every vehicle period_s >= {shortest:g} s, or leave it out"
        )
    return tuple(plans)


class RangingSchedule:
    """One vehicle's pings in time: which target is due when (round robin over its targets).

    Attributes:
        plan: The resolved plan.
        sent: Pings handed out so far.
    """

    def __init__(self, plan: RangingPlan) -> None:
        """Start before the first ping.

        Args:
            plan: The resolved plan.
        """
        self.plan = plan
        self.sent = 0

    def due(self, t: float) -> list[str]:
        """The targets of the pings that fell due since the last call, up to ``t``.

        Args:
            t: The time now (s).

        Returns:
            Their targets, oldest first (several only if calls are farther apart than the period).
        """
        n = self.plan.pings_by(t)
        targets = self.plan.targets
        out = [targets[k % len(targets)] for k in range(self.sent, n)]
        self.sent = max(self.sent, n)
        return out

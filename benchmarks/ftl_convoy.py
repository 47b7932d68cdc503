"""The ftl bench's convoy section: ``convoy-3`` and ``formation-4`` in closed loop, every pair's separation.

Runs (each seed of ``DRIFT_SEEDS``, pooled):

* ``convoy-3``: fv1 follows the LV and fv2 follows fv1 (``sim/scenarios/convoy-3.toml``);
* ``convoy-3-pair``: the two-vehicle case on the same geometry, drift and comms: the LV and
  fv1 alone (fv1 then tells no one of its plan);
* ``formation-4``: four followers of the LV at 25 m and 50 m to starboard and port
  (``sim/scenarios/formation-4.toml``).

Every pair of vehicles' true horizontal separation is sampled every log period from the
start until the LV ends its mission. A collision is an episode below ``d_min / 2`` (as in
the two-vehicle runs), and ``below_d_min_s`` is the time spent below ``d_min`` itself (the
followers' d_min; 0 is the issue's "at or above d_min"). ``mean_vs_pair`` is a follower's mean
separation from its leader over the two-vehicle case's LV-FV mean on the same geometry (the
issue asks for the convoy's within 30 %).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmarks.ftl_flight import episodes, record
from coopnav.frames import FloatArray
from coopnav.io.tables import format_table
from coopnav.parallel import ParallelConfig
from sim.engine import Simulation
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

#: The convoy scenarios flown, and the one whose two-vehicle case is flown beside it.
CONVOYS = ("convoy-3", "formation-4")
PAIRED = "convoy-3"
PAIR_SUFFIX = "-pair"
#: The issue's bound on a convoy pair's mean separation against the two-vehicle case's.
MEAN_WITHIN = 0.30
_SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True, slots=True)
class FleetFlight:
    """One flown run's separations and traffic.

    Attributes:
        separation_m: ``"a-b"`` -> the pair's true separation every log period until the LV's mission ended.
        d_min_m: ``"a-b"`` -> the d_min the pair's followers keep (the smaller of theirs).
        followed: The pairs whose second vehicle follows the first (a leader and its follower).
        log_period_s: The sampling period (s).
        messages: Packets put on the channel.
        bytes_sent: Bytes of the frames put on the channel.
        hours: Simulated hours.
        wall_s: Wall time of the run.
    """

    separation_m: dict[str, FloatArray]
    d_min_m: dict[str, float]
    followed: tuple[str, ...]
    log_period_s: float
    messages: int
    bytes_sent: int
    hours: float
    wall_s: float


def pair_case(scenario: Scenario) -> Scenario:
    """The two-vehicle case of a convoy: its leader and the first follower of it, telling no one else."""
    lv = next(v for v in scenario.vehicle if v.role == "leader")
    fv = next(v for v in scenario.vehicle if v.ftl is not None and v.ftl.leader == lv.name)
    assert fv.ftl is not None
    assert lv.leader is not None
    alone = dataclasses.replace(fv, ftl=dataclasses.replace(fv.ftl, followers=(), neighbours=()))
    leader = dataclasses.replace(lv, leader=dataclasses.replace(lv.leader, followers=(fv.name,)))
    # The convoy scenarios range only by the followers' own requests: no [[ranging]] tables to trim.
    return dataclasses.replace(scenario, name=scenario.name + PAIR_SUFFIX, vehicle=(leader, alone), ranging=())


def cases(duration_s: float | None = None, seeds: Sequence[int] = (1,)) -> dict[str, Scenario]:
    """Every convoy run by name and seed (``convoy-3/1``, ``convoy-3-pair/1``, ``formation-4/1``, ...).

    Args:
        duration_s: Shorten the runs to this (s; tests).
        seeds: Seeds of each run.

    Returns:
        Run name -> scenario.
    """
    out: dict[str, Scenario] = {}
    for name in CONVOYS:
        scenario = load_scenario(SCENARIOS_DIR / f"{name}.toml").with_overrides(duration_s=duration_s)
        runs = [scenario, pair_case(scenario)] if name == PAIRED else [scenario]
        for run, seed in itertools.product(runs, seeds):
            out[f"{run.name}/{seed}"] = run.with_overrides(seed=seed)
    return out


def fly_fleet(scenario: Scenario) -> FleetFlight:
    """Fly one run and record every pair's separation.

    Args:
        scenario: A scenario with one leader and FTL followers.

    Returns:
        The raw numbers.
    """
    sim = Simulation(scenario)
    d_min = {v.cfg.name: v.cfg.ftl.follower.ftl.d_min_m for v in sim.vehicles if v.cfg.ftl is not None}
    leader_of = {v.cfg.name: v.cfg.ftl.leader for v in sim.vehicles if v.cfg.ftl is not None}
    rec = record(sim, lambda s: [s.t, *(c for v in s.vehicles for c in (v.state.north, v.state.east))])
    a = rec.mission
    names = [v.cfg.name for v in sim.vehicles]
    separation: dict[str, FloatArray] = {}
    pair_d_min: dict[str, float] = {}
    for i, j in itertools.combinations(range(len(names)), 2):
        key = f"{names[i]}-{names[j]}"
        separation[key] = np.hypot(a[:, 1 + 2 * i] - a[:, 1 + 2 * j], a[:, 2 + 2 * i] - a[:, 2 + 2 * j])
        pair_d_min[key] = min(d_min[n] for n in (names[i], names[j]) if n in d_min)
    followed = tuple(f"{a}-{b}" for a, b in itertools.combinations(names, 2) if leader_of.get(b) == a)
    return FleetFlight(separation, pair_d_min, followed, scenario.simulation.log_period_s, rec.packets,
                       sum(sim.channel.bytes_sent.values()), sim.t / _SECONDS_PER_HOUR, rec.wall_s)  # fmt: skip


def statistics(flights: Sequence[FleetFlight]) -> dict[str, Any]:
    """A run's numbers pooled over its flights (seeds): per pair, and the traffic.

    Returns:
        ``pairs``: ``"a-b"`` -> ``min_m``, ``mean_m``, ``sd_m``, ``max_m``, ``collisions`` (episodes
        below d_min / 2, summed), ``below_d_min_s``, ``d_min_m``, ``followed`` (the second
        vehicle follows the first); and ``messages_per_hour``,
        ``bytes_per_hour``, ``seeds``, ``wall_s``.
    """
    pairs: dict[str, dict[str, float]] = {}
    for key in flights[0].separation_m:
        sep = np.concatenate([f.separation_m[key] for f in flights])
        d_min = flights[0].d_min_m[key]
        pairs[key] = {"min_m": float(sep.min()), "mean_m": float(sep.mean()), "sd_m": float(sep.std()),
                      "max_m": float(sep.max()), "d_min_m": d_min, "followed": key in flights[0].followed,
                      "collisions": sum(episodes(f.separation_m[key], d_min / 2.0) for f in flights),
                      "below_d_min_s": sum(float(np.count_nonzero(f.separation_m[key] < d_min)) * f.log_period_s
                                           for f in flights)}  # fmt: skip
    hours = sum(f.hours for f in flights)
    return {"pairs": pairs, "messages_per_hour": sum(f.messages for f in flights) / hours,
            "bytes_per_hour": sum(f.bytes_sent for f in flights) / hours, "seeds": len(flights),
            "wall_s": sum(f.wall_s for f in flights)}  # fmt: skip


def with_ratios(runs: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Each follower's mean separation from its leader over the two-vehicle case's (``mean_vs_pair``)."""
    pair_run = runs.get(PAIRED + PAIR_SUFFIX)
    if pair_run is None:
        return runs
    (reference,) = pair_run["pairs"].values()
    for st in (st for st in runs[PAIRED]["pairs"].values() if st["followed"]):
        st["mean_vs_pair"] = st["mean_m"] / reference["mean_m"]
    return runs


def measure(
    duration_s: float | None = None, seeds: Sequence[int] = (1,), parallel: ParallelConfig | None = None
) -> dict[str, dict[str, Any]]:
    """Fly every convoy run (one job each on ``parallel``) and pool each run's seeds.

    Returns:
        Run name -> :func:`statistics`, the convoy's pairs with ``mean_vs_pair``.
    """
    todo = cases(duration_s, seeds)
    flown = dict(zip(todo, (parallel or ParallelConfig()).map(fly_fleet, todo.values()), strict=True))
    grouped: dict[str, list[FleetFlight]] = {}
    for name, flight in flown.items():
        grouped.setdefault(name.split("/")[0], []).append(flight)
    return with_ratios({name: statistics(fl) for name, fl in grouped.items()})


def markdown(runs: dict[str, dict[str, Any]]) -> list[str]:
    """The convoy section of ``ftl.md``."""
    rows: list[dict[str, object]] = []
    for name, run in runs.items():
        for key, st in run["pairs"].items():
            rows.append({"run": name, "pair": key, "mean_m": st["mean_m"], "sd_m": st["sd_m"], "min_m": st["min_m"],
                         "max_m": st["max_m"], "below_d_min_s": st["below_d_min_s"], "collisions": st["collisions"],
                         "mean_vs_pair": st.get("mean_vs_pair", math.nan)})  # fmt: skip
    seeds = max(run["seeds"] for run in runs.values())
    traffic = ", ".join(f"{n} {r['messages_per_hour']:.0f} packets / {r['bytes_per_hour']:.0f} B per hour"
                        for n, r in runs.items())  # fmt: skip
    intro = (__doc__ or "").split("\n\n", 1)[1].strip()
    return ["## Convoys and formations", "", intro, "", f"Seeds pooled: {seeds}. Traffic: {traffic}.", "",
            "```", format_table(rows).rstrip(), "```", ""]  # fmt: skip

"""One follow-the-leader flight: a scenario flown in closed loop, its separation and traffic recorded.

Shared by :mod:`benchmarks.ftl_bench` (the named runs) and
:mod:`benchmarks.ftl_montecarlo` (the randomised missions).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coopnav.frames import FloatArray
from coopnav.messages import CommsEvent, Message
from sim.engine import Simulation
from sim.ftl_behaviour import FtlFollowerBehaviour
from sim.scenario import Scenario

#: Every how many seconds a flight keeps a sample of its series (for the plots).
_SERIES_EVERY_S = 5.0
_SECONDS_PER_HOUR = 3600.0


def with_ftl(scenario: Scenario, **changes: Any) -> Scenario:
    """The scenario with the FTL vehicle's settings changed (``follower`` keys go to its FtlFollowerConfig)."""
    vehicles = []
    follower_changes = changes.pop("follower", {})
    for v in scenario.vehicle:
        if v.role == "ftl" and v.ftl is not None:
            follower = dataclasses.replace(v.ftl.follower, **follower_changes)
            vehicles.append(dataclasses.replace(v, ftl=dataclasses.replace(v.ftl, follower=follower, **changes)))
        else:
            vehicles.append(v)
    return dataclasses.replace(scenario, vehicle=tuple(vehicles))


@dataclass(frozen=True, slots=True)
class Flight:
    """One flown run's raw numbers.

    Attributes:
        separation_m: True separation every log period until the LV's mission ended.
        relative_error_m: Error of the FV's LV estimate at the same times (NaN before it has one).
        messages: Packets put on the channel.
        bytes_sent: Bytes of the status frames and requests put on the channel (pings carry none).
        hours: Simulated hours.
        status_requests: The FV's status requests.
        range_requests: The FV's range requests.
        procedures: Correction procedures flown.
        d_min_m: The planner's d_min.
        wall_s: Wall time of the run.
        series: Time series for the plots (every ``_SERIES_EVERY_S``).
    """

    separation_m: FloatArray
    relative_error_m: FloatArray
    messages: int
    bytes_sent: int
    hours: float
    status_requests: int
    range_requests: int
    procedures: int
    d_min_m: float
    wall_s: float
    series: dict[str, list[float]]


@dataclass(frozen=True, slots=True)
class Recording:
    """A simulation run with one row per log tick.

    Attributes:
        rows: Every tick's row, ``(ticks, k)``; column 0 is the time.
        end_t: When the LV ended its mission (the run's end if it did not).
        packets: Packets put on the channel.
        wall_s: Wall time of the run.
    """

    rows: FloatArray
    end_t: float
    packets: int
    wall_s: float

    @property
    def mission(self) -> FloatArray:
        """The rows until the LV ended its mission (the separation statistics' samples)."""
        return self.rows[self.rows[:, 0] <= self.end_t]


def record(sim: Simulation, row: Callable[[Simulation], Sequence[float]]) -> Recording:
    """Run a simulation to its end, recording ``row(sim)`` at every log tick and the packets sent."""
    lv = next(v for v in sim.vehicles if v.cfg.role == "leader")
    rows: list[Sequence[float]] = []
    end: list[float] = []
    sent = 0

    def sink(msg: Message) -> None:
        nonlocal sent
        if isinstance(msg, CommsEvent) and msg.kind == "sent":
            sent += 1

    def tick(s: Simulation) -> None:
        if lv.behaviour.state == "done" and not end:
            end.append(s.t)
        rows.append(row(s))

    started = time.perf_counter()
    sim.run(sink, on_log_tick=tick)
    return Recording(np.array(rows, dtype=np.float64), end[0] if end else sim.t, sent, time.perf_counter() - started)


def fly(scenario: Scenario) -> Flight:
    """Fly one run and record it.

    Args:
        scenario: A scenario with one leader and one FTL follower.

    Returns:
        The raw numbers.
    """
    sim = Simulation(scenario)
    lv = next(v for v in sim.vehicles if v.cfg.role == "leader")
    fv = next(v for v in sim.vehicles if v.cfg.role == "ftl")
    assert isinstance(fv.behaviour, FtlFollowerBehaviour)
    follower = fv.behaviour.controller.follower

    def row(s: Simulation) -> tuple[float, ...]:
        est = follower.lv_estimate
        rel_true = (lv.state.north - fv.state.north, lv.state.east - fv.state.east)
        err = math.nan
        if est is not None:
            err = math.hypot(est[0] - fv.dr.north - rel_true[0], est[1] - fv.dr.east - rel_true[1])
        return (s.t, math.hypot(*rel_true), err, lv.state.north, lv.state.east, fv.state.north, fv.state.east)

    rec = record(sim, row)
    mission = rec.mission
    step = max(1, round(_SERIES_EVERY_S / scenario.simulation.log_period_s))
    columns = ("t", "sep", "err", "lv_n", "lv_e", "fv_n", "fv_e")
    return Flight(
        separation_m=mission[:, 1], relative_error_m=mission[:, 2], messages=rec.packets,
        bytes_sent=sum(sim.channel.bytes_sent.values()),
        hours=sim.t / _SECONDS_PER_HOUR, status_requests=follower.status_requests,
        range_requests=follower.range_requests, procedures=follower.procedures,
        d_min_m=fv.behaviour.config.follower.ftl.d_min_m, wall_s=rec.wall_s,
        series={k: rec.rows[::step, i].round(2).tolist() for i, k in enumerate(columns)},
    )  # fmt: skip


def episodes(separation_m: FloatArray, threshold_m: float) -> int:
    """Episodes of a separation series below a threshold (each run of samples below it counts once)."""
    below = separation_m < threshold_m
    return int(np.count_nonzero(below[1:] & ~below[:-1])) + int(below[0]) if below.size else 0


def collisions(flight: Flight) -> int:
    """Episodes of true separation below ``d_min / 2`` in one flight."""
    return episodes(flight.separation_m, flight.d_min_m / 2.0)


def statistics(flights: Sequence[Flight]) -> dict[str, Any]:
    """The benchmark's numbers for one run, pooled over its flights (seeds).

    Args:
        flights: The run's flights (one per seed).

    Returns:
        ``mean_m``, ``sd_m``, ``min_m``, ``max_m`` of the pooled separation samples,
        ``collisions`` summed (episodes below ``d_min / 2``), ``messages_per_hour``
        over all flights, request counts, ``seeds``, and where the FV had an LV
        estimate the worst and the mean relative error.
    """
    sep = np.concatenate([f.separation_m for f in flights])
    errors = np.concatenate([f.relative_error_m for f in flights])
    errors = errors[np.isfinite(errors)]
    hours = sum(f.hours for f in flights)
    stats: dict[str, Any] = {
        "mean_m": float(sep.mean()), "sd_m": float(sep.std()), "min_m": float(sep.min()), "max_m": float(sep.max()),
        "collisions": sum(map(collisions, flights)), "messages_per_hour": sum(f.messages for f in flights) / hours,
        "bytes_per_hour": sum(f.bytes_sent for f in flights) / hours,
        "status_requests": sum(f.status_requests for f in flights),
        "range_requests": sum(f.range_requests for f in flights),
        "procedures": sum(f.procedures for f in flights), "seeds": len(flights),
        "wall_s": sum(f.wall_s for f in flights),
    }  # fmt: skip
    if errors.size:
        stats["max_relative_error_m"] = float(errors.max())
        stats["mean_relative_error_m"] = float(errors.mean())
        stats["rms_relative_error_m"] = float(np.sqrt(np.mean(errors**2)))
    return stats

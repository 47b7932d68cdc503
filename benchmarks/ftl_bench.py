"""``coopnav bench ftl``: follow-the-leader flown in closed loop, against the thesis's Ch. VII numbers.

Runs (each a whole simulated mission, seed 1):

* ``perfect-comms``: the 21-leg raster, perfect navigation and comms (thesis
  17.7 / 3.8 / 8.3 / 22.8 m);
* ``dead-zone-60s``: the same with a 60 s dead zone after leg 4, the FV riding
  through on the LV's known plan (thesis 24 / 15.5 / 8.1 / 87.4 m);
* ``dead-zone-60s-loiter``: the same with the thesis's plain loiter at the
  status timeout, for comparison;
* ``drift-<estimator>``: over 2 h on the same raster geometry with 2-3 %DT
  drift on both vehicles and lossy, noisy comms, once per onboard estimator
  and seed (``DRIFT_SEEDS`` seeds: the comms losses, range noise and DR noise
  differ; the statistics pool every seed's samples, collisions are summed,
  the worst relative error is the worst of any seed).

Separation is the true horizontal distance, sampled every second from the
start until the LV ends its mission (the FV then loiters by it). A collision is an episode of true
separation below ``d_min / 2``. Messages are every packet put on the channel
(status requests, reports and ranging pings). For the drift runs the largest
true error of the FV's idea of where the LV is (relative to itself) is given.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.ftl_figure import figure
from benchmarks.options import BenchOptions
from coopnav.estimators.closed_form import ClosedFormConfig
from coopnav.frames import FloatArray
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_table
from coopnav.messages import CommsEvent, Message
from coopnav.parallel import ParallelConfig
from coopnav.plots.render import figure_bytes
from sim.engine import Simulation
from sim.ftl_behaviour import FtlFollowerBehaviour
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

_LOG = logging.getLogger(__name__)
#: The onboard estimators flown on the drift runs: registry names, and ``"none"``.
ESTIMATORS = ("none", "closed-form", "ekf", "fg-isam2")
THESIS = {
    "perfect-comms": {"mean_m": 17.7, "sd_m": 3.8, "min_m": 8.3, "max_m": 22.8},
    "dead-zone-60s": {"mean_m": 24.0, "sd_m": 15.5, "min_m": 8.1, "max_m": 87.4},
}
_SECONDS_PER_HOUR = 3600.0
#: Time series are kept every this many seconds for the plots.
_SERIES_EVERY_S = 5.0
#: The closed form's TPs (LV frame: ahead, starboard): astern and to each side of the LV, a 60 m
#: baseline about 40 m behind it, inside the Matos optimal area (the LV within 4x the baseline).
_CLOSED_FORM_TPS = ((-40.0, 30.0), (-40.0, -30.0))
#: The closed form's settings onboard: a 20 m least TP baseline, as the simulated FV has always
#: flown it (the registry's default is 50 m).
_CLOSED_FORM = ClosedFormConfig(min_baseline_m=20.0)
#: Seeds of each drift run.
DRIFT_SEEDS = (1, 2, 3, 4)


def _with_ftl(scenario: Scenario, **changes: Any) -> Scenario:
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


def cases(duration_s: float | None = None, seeds: tuple[int, ...] = DRIFT_SEEDS) -> dict[str, Scenario]:
    """Every benchmark run by name, drift runs as ``drift-<estimator>/<seed>``.

    Args:
        duration_s: Shorten the drift runs to this (s; tests).
        seeds: Seeds of the drift runs.

    Returns:
        Run name -> scenario.
    """
    raster = load_scenario(SCENARIOS_DIR / "thesis-raster.toml")
    dead = load_scenario(SCENARIOS_DIR / "thesis-raster-dead-zone.toml")
    drift = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=duration_s)
    out = {
        "perfect-comms": raster,
        "dead-zone-60s": dead,
        # The thesis's FV: no prediction past the current waypoint, no early retry.
        "dead-zone-60s-loiter": _with_ftl(dead, follower={"max_prediction_s": 0.0, "retry_s": 60.0}),
    }
    for est in ESTIMATORS:
        closed_form = est == "closed-form"
        settings: dict[str, Any] = {"estimator": est, "estimator_config": _CLOSED_FORM if closed_form else None,
                                    "follower": {"test_points": _CLOSED_FORM_TPS} if closed_form else {}}  # fmt: skip
        for seed in seeds:
            out[f"drift-{est}/{seed}"] = _with_ftl(drift.with_overrides(seed=seed), **settings)
    return out


@dataclass(frozen=True, slots=True)
class Flight:
    """One flown run's raw numbers.

    Attributes:
        separation_m: True separation every log period until the LV's mission ended.
        relative_error_m: Error of the FV's LV estimate at the same times (NaN before it has one).
        messages: Packets put on the channel.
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
    hours: float
    status_requests: int
    range_requests: int
    procedures: int
    d_min_m: float
    wall_s: float
    series: dict[str, list[float]]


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
    rows: list[tuple[float, float, float, float, float, float, float]] = []
    end: list[float] = []
    sent = 0

    def sink(msg: Message) -> None:
        nonlocal sent
        if isinstance(msg, CommsEvent) and msg.kind == "sent":
            sent += 1

    def tick(s: Simulation) -> None:
        if lv.behaviour.state == "done" and not end:
            end.append(s.t)
        est = follower.lv_estimate
        rel_true = (lv.state.north - fv.state.north, lv.state.east - fv.state.east)
        err = math.nan
        if est is not None:
            err = math.hypot(est[0] - fv.dr.north - rel_true[0], est[1] - fv.dr.east - rel_true[1])
        rows.append((s.t, math.hypot(*rel_true), err, lv.state.north, lv.state.east, fv.state.north, fv.state.east))

    started = time.perf_counter()
    sim.run(sink, on_log_tick=tick)
    a = np.array(rows)
    mission = a[a[:, 0] <= (end[0] if end else sim.t)]
    step = max(1, round(_SERIES_EVERY_S / scenario.simulation.log_period_s))
    columns = ("t", "sep", "err", "lv_n", "lv_e", "fv_n", "fv_e")
    return Flight(
        separation_m=mission[:, 1], relative_error_m=mission[:, 2], messages=sent,
        hours=sim.t / _SECONDS_PER_HOUR, status_requests=follower.status_requests,
        range_requests=follower.range_requests, procedures=follower.procedures,
        d_min_m=fv.behaviour.config.follower.ftl.d_min_m, wall_s=time.perf_counter() - started,
        series={k: a[::step, i].round(2).tolist() for i, k in enumerate(columns)},
    )  # fmt: skip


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
    collisions = 0
    for f in flights:
        below = f.separation_m < f.d_min_m / 2.0
        collisions += int(np.count_nonzero(below[1:] & ~below[:-1])) + int(below[0])
    errors = np.concatenate([f.relative_error_m for f in flights])
    errors = errors[np.isfinite(errors)]
    hours = sum(f.hours for f in flights)
    stats: dict[str, Any] = {
        "mean_m": float(sep.mean()), "sd_m": float(sep.std()), "min_m": float(sep.min()), "max_m": float(sep.max()),
        "collisions": collisions, "messages_per_hour": sum(f.messages for f in flights) / hours,
        "status_requests": sum(f.status_requests for f in flights),
        "range_requests": sum(f.range_requests for f in flights),
        "procedures": sum(f.procedures for f in flights), "seeds": len(flights),
        "wall_s": sum(f.wall_s for f in flights),
    }  # fmt: skip
    if errors.size:
        stats["max_relative_error_m"] = float(errors.max())
        stats["mean_relative_error_m"] = float(errors.mean())
    return stats


def measure(duration_s: float | None = None, parallel: ParallelConfig | None = None) -> dict[str, dict[str, Any]]:
    """Fly every run (one job each on ``parallel``) and pool each run's seeds.

    Every flight's random numbers come from its scenario's seed alone, so the
    numbers are the same on every executor (only the wall times differ).

    Args:
        duration_s: Shorten the drift runs to this (s; tests).
        parallel: Where the flights run (default: a local process pool).

    Returns:
        Run name -> ``{"stats", "series"}`` (the series of its first seed).
    """
    todo = cases(duration_s)
    flown = dict(zip(todo, (parallel or ParallelConfig()).map(fly, todo.values()), strict=True))
    grouped: dict[str, list[Flight]] = {}
    for name, flight in flown.items():
        grouped.setdefault(name.split("/")[0], []).append(flight)
    return {name: {"stats": statistics(fl), "series": fl[0].series} for name, fl in grouped.items()}


def table_rows(runs: dict[str, dict[str, Any]]) -> list[dict[str, object]]:
    """One row per run, with the thesis's numbers where it has them."""
    rows: list[dict[str, object]] = []
    for name, run in runs.items():
        st = run["stats"]
        thesis = THESIS.get(name, {})
        quoted = " / ".join(f"{thesis[k]:g}" for k in ("mean_m", "sd_m", "min_m", "max_m")) if thesis else ""
        rows.append({"run": name, **{k: st[k] for k in ("mean_m", "sd_m", "min_m", "max_m", "collisions")},
                     "msgs_per_h": st["messages_per_hour"], "max_rel_err_m": st.get("max_relative_error_m", math.nan),
                     "thesis": quoted})  # fmt: skip
    return rows


def write(runs: dict[str, dict[str, Any]], out_dir: Path) -> None:
    """Write ``ftl.json`` (statistics), ``ftl_series.json`` (time series), ``ftl.md`` and ``ftl.png``."""
    stats = {name: run["stats"] for name, run in runs.items()}
    with staged_files(out_dir) as stage:
        (stage / "ftl.json").write_text(json.dumps(stats, indent=2) + "\n")
        (stage / "ftl_series.json").write_text(json.dumps({n: r["series"] for n, r in runs.items()}) + "\n")
        md = ["# Follow-the-leader in closed loop", "", (__doc__ or "").split("\n\n", 1)[1].strip(), "",
              "```", format_table(table_rows(runs)).rstrip(), "```", ""]  # fmt: skip
        (stage / "ftl.md").write_text("\n".join(md))
        (stage / "ftl.png").write_bytes(figure_bytes(figure(runs, ESTIMATORS), "png"))


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Measure, write and print the table.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options (default: a local process pool).

    Returns:
        0.
    """
    runs = measure(parallel=(options or BenchOptions()).parallel)
    write(runs, out_dir)
    print(format_table(table_rows(runs)), end="")
    return 0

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
  the worst relative error is the worst of any seed). Status reports and
  requests travel as float64 records;
* ``drift-fg-isam2-<frame>``: the factor-graph drift run with the status
  reports and requests in a real modem frame (``mini96``, ``micromodem32``:
  :mod:`coopnav.comms.formats`), for accuracy against bytes per hour;
* ``drift-fg-isam2-largest``: the factor-graph drift run with the carrot's
  allowance three sigmas of the estimate's largest uncertainty in any direction
  (``offset_rule="largest"``, the rule before) instead of the scenario's chance
  constraint on the separation along the line between the vehicles.

Convoys and formations (``convoy-3``, its two-vehicle case, ``formation-4``:
:mod:`benchmarks.ftl_convoy`) are flown on the drift runs' seeds, every pair's
separation in the ``convoy`` entry of ``ftl.json`` and its section of ``ftl.md``.

``coopnav bench ftl --missions N`` adds a Monte Carlo of ``N`` randomised
drift missions (:mod:`benchmarks.ftl_montecarlo`), in ``ftl_montecarlo.json``
and its section of ``ftl.md``.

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
from pathlib import Path
from typing import Any

from benchmarks import ftl_convoy, ftl_montecarlo
from benchmarks.ftl_figure import figure
from benchmarks.ftl_flight import Flight, fly, statistics, with_ftl
from benchmarks.options import BenchOptions
from coopnav.estimators.closed_form import ClosedFormConfig
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_table
from coopnav.parallel import ParallelConfig
from coopnav.plots.render import figure_bytes
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

_LOG = logging.getLogger(__name__)
#: The onboard estimators flown on the drift runs: registry names, and ``"none"``.
ESTIMATORS = ("none", "closed-form", "ekf", "fg-isam2")
THESIS = {
    "perfect-comms": {"mean_m": 17.7, "sd_m": 3.8, "min_m": 8.3, "max_m": 22.8},
    "dead-zone-60s": {"mean_m": 24.0, "sd_m": 15.5, "min_m": 8.1, "max_m": 87.4},
}
#: The estimator flown in every frame format, and the packed formats (float64 is the drift run itself).
FRAME_ESTIMATOR = "fg-isam2"
FRAMES = ("mini96", "micromodem32")
#: The Monte Carlo's frame: the micro-modem's, the tightest a real link gives.
MONTE_CARLO_FRAME = "micromodem32"
#: The ``largest`` rule's allowance in the comparison run: three sigmas, as the scenario had it.
LARGEST_SIGMAS = 3.0
#: The closed form's TPs (LV frame: ahead, starboard): astern and to each side of the LV, a 60 m
#: baseline about 40 m behind it, inside the Matos optimal area (the LV within 4x the baseline).
_CLOSED_FORM_TPS = ((-40.0, 30.0), (-40.0, -30.0))
#: The closed form's settings onboard: a 20 m least TP baseline, as the simulated FV has always
#: flown it (the registry's default is 50 m).
_CLOSED_FORM = ClosedFormConfig(min_baseline_m=20.0)
#: Seeds of each drift run.
DRIFT_SEEDS = (1, 2, 3, 4)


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
        "dead-zone-60s-loiter": with_ftl(dead, follower={"max_prediction_s": 0.0, "retry_s": 60.0}),
    }
    for est in ESTIMATORS:
        closed_form = est == "closed-form"
        settings: dict[str, Any] = {"estimator": est, "estimator_config": _CLOSED_FORM if closed_form else None,
                                    "follower": {"test_points": _CLOSED_FORM_TPS} if closed_form else {}}  # fmt: skip
        for seed in seeds:
            out[f"drift-{est}/{seed}"] = with_ftl(drift.with_overrides(seed=seed), **settings)
    for frame in FRAMES:
        framed = dataclasses.replace(drift, modem=dataclasses.replace(drift.modem, frame=frame))
        for seed in seeds:
            out[f"drift-{FRAME_ESTIMATOR}-{frame}/{seed}"] = with_ftl(framed.with_overrides(seed=seed),
                                                                      estimator=FRAME_ESTIMATOR)  # fmt: skip
    planner = next(v.ftl for v in drift.vehicle if v.ftl is not None).follower.ftl
    largest = dataclasses.replace(planner, offset_rule="largest", offset_sigmas=LARGEST_SIGMAS)
    for seed in seeds:
        seeded = drift.with_overrides(seed=seed)
        out[f"drift-{FRAME_ESTIMATOR}-largest/{seed}"] = with_ftl(seeded, estimator=FRAME_ESTIMATOR,
                                                                  follower={"ftl": largest})  # fmt: skip
    return out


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
                     "msgs_per_h": st["messages_per_hour"], "bytes_per_h": st.get("bytes_per_hour", math.nan),
                     "rms_rel_err_m": st.get("rms_relative_error_m", math.nan),
                     "max_rel_err_m": st.get("max_relative_error_m", math.nan), "thesis": quoted})  # fmt: skip
    return rows


def write(
    runs: dict[str, dict[str, Any]],
    out_dir: Path,
    monte_carlo: dict[str, Any] | None = None,
    convoy: dict[str, dict[str, Any]] | None = None,
) -> None:
    """Write ``ftl.json`` (statistics), ``ftl_series.json`` (time series), ``ftl.md``, ``ftl.png``.

    With a Monte Carlo's summary, also ``ftl_montecarlo.json`` and its section of ``ftl.md``;
    with the convoy runs (:func:`benchmarks.ftl_convoy.measure`), their ``convoy`` entry in
    ``ftl.json`` and their section of ``ftl.md``.
    """
    stats: dict[str, Any] = {name: run["stats"] for name, run in runs.items()}
    if convoy is not None:
        stats["convoy"] = convoy
    with staged_files(out_dir) as stage:
        (stage / "ftl.json").write_text(json.dumps(stats, indent=2) + "\n")
        (stage / "ftl_series.json").write_text(json.dumps({n: r["series"] for n, r in runs.items()}) + "\n")
        md = ["# Follow-the-leader in closed loop", "", (__doc__ or "").split("\n\n", 1)[1].strip(), "",
              "```", format_table(table_rows(runs)).rstrip(), "```", ""]  # fmt: skip
        if convoy is not None:
            md += ftl_convoy.markdown(convoy)
        if monte_carlo is not None:
            (stage / "ftl_montecarlo.json").write_text(json.dumps(monte_carlo, indent=2) + "\n")
            md += ftl_montecarlo.markdown(monte_carlo)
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
    opts = options or BenchOptions()
    runs = measure(parallel=opts.parallel)
    convoy = ftl_convoy.measure(seeds=DRIFT_SEEDS, parallel=opts.parallel)
    mc = None
    if opts.missions:
        mc = ftl_montecarlo.monte_carlo(opts.missions, estimator=FRAME_ESTIMATOR, frame=MONTE_CARLO_FRAME,
                                        parallel=opts.parallel)  # fmt: skip
    write(runs, out_dir, mc, convoy)
    print(format_table(table_rows(runs)), end="")
    print("\n".join(ftl_convoy.markdown(convoy)))
    if mc is not None:
        print("\n".join(ftl_montecarlo.markdown(mc)))
    return 0

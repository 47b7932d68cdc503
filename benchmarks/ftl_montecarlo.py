"""``coopnav bench ftl --missions N``: follow-the-leader over many randomised drift missions.

Each mission is the ``ftl-drift`` scenario (2 h on the thesis's raster with an
onboard estimator) with its own seed and, drawn from that mission's own
generator so any mission can be flown again alone:

* each vehicle's DR drift uniform in 1-3 %DT, split at a uniform angle between
  compass bias (cross-track) and speed-log scale (along-track), random signs;
* packet loss uniform in 0-30 %;
* zero to two dead zones of 30-120 s, anywhere after the first ten minutes;
* the status frame format (``float64``, ``mini96`` or ``micromodem32``) given.

A collision is an episode of true separation below ``d_min / 2`` (as in
:mod:`benchmarks.ftl_bench`). With ``k`` collisions in ``T`` flown hours the
95 % upper bound on the rate is the Poisson one, ``chi2(0.95; 2k + 2) / (2T)``
(``-ln(0.05) / T``, about ``3 / T``, for ``k = 0``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import chi2

from benchmarks.ftl_flight import Flight, collisions, fly, statistics, with_ftl
from coopnav.parallel import ParallelConfig
from sim.modem import DeadZone
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario

#: Where every mission's draws start: mission i uses ``default_rng([DRAW_SEED, i])``.
DRAW_SEED = 20261217
DRIFT_PERCENT_DT = (1.0, 3.0)
LOSS = (0.0, 0.3)
MAX_DEAD_ZONES = 2
DEAD_ZONE_S = (30.0, 120.0)
#: No dead zone in the first ten minutes: the FV has not yet found the LV then.
DEAD_ZONE_AFTER_S = 600.0
CONFIDENCE = 0.95
PERCENTILES = (0.1, 1.0, 5.0, 50.0, 95.0, 99.0)
_PERCENT = 100.0
_SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True, slots=True)
class MissionDraw:
    """What one mission drew.

    Attributes:
        index: The mission's number (its seed is ``index + 1``).
        drift_percent_dt: Each vehicle's DR drift (%DT), leader first.
        loss_probability: The packet loss rate.
        dead_zones_s: Each dead zone's ``(start, duration)``.
    """

    index: int
    drift_percent_dt: tuple[float, ...]
    loss_probability: float
    dead_zones_s: tuple[tuple[float, float], ...]


def draw(index: int, duration_s: float, vehicles: int = 2) -> MissionDraw:
    """Mission ``index``'s random settings, from its own generator."""
    rng = np.random.default_rng([DRAW_SEED, index])
    drift = tuple(float(rng.uniform(*DRIFT_PERCENT_DT)) for _ in range(vehicles))
    loss = float(rng.uniform(*LOSS))
    zones = []
    for _ in range(int(rng.integers(0, MAX_DEAD_ZONES + 1))):
        length = float(rng.uniform(*DEAD_ZONE_S))
        zones.append((float(rng.uniform(DEAD_ZONE_AFTER_S, max(DEAD_ZONE_AFTER_S, duration_s - length))), length))
    return MissionDraw(index, drift, loss, tuple(sorted(zones)))


def _nav_error(drift_percent_dt: float, rng: np.random.Generator) -> dict[str, float]:
    """A compass bias and a speed scale whose DR drift is ``drift_percent_dt`` %DT together."""
    split = float(rng.uniform(0.0, math.pi / 2.0))
    total = drift_percent_dt / _PERCENT
    sign_bias, sign_scale = (1.0 if rng.random() < 0.5 else -1.0 for _ in range(2))
    return {"compass_bias_deg": sign_bias * math.degrees(math.asin(total * math.cos(split))),
            "speed_scale_error": sign_scale * total * math.sin(split)}  # fmt: skip


def mission(index: int, estimator: str = "fg-isam2", frame: str = "float64",
            duration_s: float | None = None) -> tuple[MissionDraw, Scenario]:  # fmt: skip
    """Mission ``index``'s scenario and what it drew."""
    base = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(seed=index + 1, duration_s=duration_s)
    d = draw(index, base.simulation.duration_s, len(base.vehicle))
    rng = np.random.default_rng([DRAW_SEED, index, 1])
    vehicles = tuple(
        dataclasses.replace(v, nav_error=dataclasses.replace(v.nav_error, **_nav_error(p, rng)))
        for v, p in zip(base.vehicle, d.drift_percent_dt, strict=True)
    )
    zones = tuple(DeadZone(duration_s=length, start_s=start) for start, length in d.dead_zones_s)
    modem = dataclasses.replace(base.modem, loss_probability=d.loss_probability, dead_zones=zones, frame=frame)
    scenario = with_ftl(dataclasses.replace(base, vehicle=vehicles, modem=modem), estimator=estimator)
    return d, scenario


def rate_upper_bound(events: int, hours: float, confidence: float = CONFIDENCE) -> float:
    """The Poisson upper confidence bound on an event rate per hour."""
    return float(chi2.ppf(confidence, 2 * events + 2)) / (2.0 * hours)


def summarise(draws: Sequence[MissionDraw], flights: Sequence[Flight]) -> dict[str, Any]:
    """The Monte Carlo's numbers: collisions and their rate bound, the separation's spread, the traffic."""
    pooled = statistics(flights)
    sep = np.concatenate([f.separation_m for f in flights])
    per = [collisions(f) for f in flights]
    hours = sum(f.hours for f in flights)
    return {
        "missions": len(flights), "hours": hours, "collisions": pooled["collisions"],
        "missions_with_collision": [d.index for d, c in zip(draws, per, strict=True) if c],
        "collision_rate_upper_95_per_h": rate_upper_bound(pooled["collisions"], hours),
        "separation_m": {"mean": pooled["mean_m"], "sd": pooled["sd_m"], "min": pooled["min_m"],
                         **{f"p{p:g}": float(np.percentile(sep, p)) for p in PERCENTILES}},
        "min_separation_by_mission_m": [float(f.separation_m.min()) for f in flights],
        "messages_per_hour": pooled["messages_per_hour"], "bytes_per_hour": pooled["bytes_per_hour"],
        "wall_s": pooled["wall_s"],
    }  # fmt: skip


def monte_carlo(missions: int, *, estimator: str = "fg-isam2", frame: str = "float64",
                duration_s: float | None = None, parallel: ParallelConfig | None = None) -> dict[str, Any]:  # fmt: skip
    """Fly ``missions`` randomised missions (one job each) and summarise them."""
    todo = [mission(i, estimator, frame, duration_s) for i in range(missions)]
    flights = list((parallel or ParallelConfig()).map(fly, [s for _, s in todo]))
    out = summarise([d for d, _ in todo], flights)
    out.update({"estimator": estimator, "frame": frame, "draw_seed": DRAW_SEED,
                "draws": [dataclasses.asdict(d) for d, _ in todo]})  # fmt: skip
    return out


def markdown(mc: dict[str, Any]) -> list[str]:
    """The Monte Carlo's section of ``ftl.md``."""
    s = mc["separation_m"]
    return [
        f"## Monte Carlo: {mc['missions']} missions, {mc['hours']:.0f} h ({mc['estimator']}, {mc['frame']} frames)",
        "",
        "Each mission draws each vehicle's drift (1-3 %DT), the packet loss (0-30 %) and up to two dead zones "
        f"(30-120 s); see `benchmarks/ftl_montecarlo.py` (draw seed {mc['draw_seed']}).",
        "",
        f"- Collisions (separation below d_min / 2): {mc['collisions']}; the 95 % upper bound on the rate is "
        f"{mc['collision_rate_upper_95_per_h']:.4f} per hour.",
        f"- Separation: mean {s['mean']:.2f} m, sd {s['sd']:.2f}, min {s['min']:.2f}, percentiles "
        + ", ".join(f"{k} {v:.2f}" for k, v in s.items() if k.startswith("p"))
        + " m.",
        f"- Traffic: {mc['messages_per_hour']:.1f} packets and {mc['bytes_per_hour']:.0f} bytes per hour.",
        "",
    ]

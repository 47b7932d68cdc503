"""The thesis's five experiments (Figs. 47, 49, 51, 52 and 53-56) over the study model."""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from coopnav import limits, validate
from coopnav.correction import TestPointLayout
from coopnav.errors import ConfigError
from coopnav.frames import FloatArray, left_normal
from coopnav.parallel import SERIAL, ParallelConfig
from sim.study.config import StudyConfig
from sim.study.model import Round, run_rounds

_P95 = 95.0


@dataclass(frozen=True, slots=True)
class StudyResult:
    """Every correction of one study setting.

    Attributes:
        config: The setting.
        lv_bias_deg: LV bias of each run ``(R,)``.
        fv_bias_deg: FV bias of each run ``(R,)``.
        rounds: One :class:`~sim.study.model.Round` per correction.
    """

    config: StudyConfig
    lv_bias_deg: FloatArray
    fv_bias_deg: FloatArray
    rounds: tuple[Round, ...]

    def _all(self, attr: str) -> FloatArray:
        return np.concatenate([np.asarray(getattr(r, attr), dtype=np.float64) for r in self.rounds])

    def summary(self, x: float | None = None) -> dict[str, float]:
        """Statistics over every correction (all runs, all rounds).

        Args:
            x: The swept value this setting stands for, included as ``x``.

        Returns:
            ``x``, ``pre_error_mean_m``, ``residual_mean_m``, ``residual_p95_m``,
            ``residual_max_m``, ``improvement_mean_m``, ``percent_reduction_mean``,
            ``inconsistent_fraction`` and ``n_runs``.
        """
        pre, res = self._all("pre_error_m"), self._all("residual_m")
        consistent = self._all("consistent")
        out: dict[str, float] = {} if x is None else {"x": x}
        out |= {
            "pre_error_mean_m": float(pre.mean()),
            "residual_mean_m": float(res.mean()),
            "residual_p95_m": float(np.percentile(res, _P95)),
            "residual_max_m": float(res.max()),
            "improvement_mean_m": float(self._all("improvement_m").mean()),
            "percent_reduction_mean": float(self._all("percent_reduction").mean()),
            "inconsistent_fraction": float(1.0 - consistent.mean()),
            "n_runs": len(res),
        }
        return out


def run_study(cfg: StudyConfig, rng: np.random.Generator | None = None) -> StudyResult:
    """Run every bias combination ``cfg.iterations`` times.

    Args:
        cfg: The setting.
        rng: The generator to draw spurious ranges from (default: seeded by ``cfg.seed``).

    Returns:
        The result.
    """
    gen = np.random.default_rng(cfg.seed) if rng is None else rng
    lv, fv = cfg.bias_grid_deg()
    lv_deg = np.tile(lv, cfg.iterations)
    fv_deg = np.tile(fv, cfg.iterations)
    rounds = run_rounds(cfg, np.radians(lv_deg), np.radians(fv_deg), gen)
    return StudyResult(cfg, lv_deg, fv_deg, tuple(rounds))


def _two_tp(cfg: StudyConfig, sweep: str) -> tuple[FloatArray, FloatArray]:
    pts = cfg.test_points.horizontal
    if len(pts) != 2:
        raise ConfigError(f"the {sweep} sweep moves a two-TP baseline; --tps has {len(pts)} TPs")
    return pts[0], pts[1]


def with_baseline_length(cfg: StudyConfig, length_m: float) -> StudyConfig:
    """Stretch the two-TP baseline about its midpoint to ``length_m`` (Fig. 48).

    Args:
        cfg: The setting whose layout is stretched.
        length_m: The new baseline length (> 0).

    Returns:
        The new setting.
    """
    validate.positive("baseline length", length_m, "m", limits.DISTANCE_M)
    a, b = _two_tp(cfg, "baseline-length")
    mid, half = (a + b) / 2.0, (a - b) / 2.0
    half = half / np.hypot(*half) * length_m / 2.0
    depths = cfg.test_points.depths
    layout = TestPointLayout.from_pairs(np.column_stack([np.array([mid + half, mid - half]), depths]))
    return dataclasses.replace(cfg, test_points=layout)


def with_baseline_distance(cfg: StudyConfig, distance_m: float) -> StudyConfig:
    """Move the two-TP baseline so the LV (the origin) is ``distance_m`` from it (Fig. 50).

    Args:
        cfg: The setting whose layout is moved.
        distance_m: The LV's new perpendicular distance from the baseline (>= 0).

    Returns:
        The new setting.
    """
    validate.non_negative("baseline distance", distance_m, "m", limits.DISTANCE_M)
    a, b = _two_tp(cfg, "baseline-distance")
    u = (a - b) / np.hypot(*(a - b))
    normal = left_normal(u)
    side = 1.0 if float(-(a @ normal)) >= 0.0 else -1.0  # keep the LV on its side
    along = float(a @ u)
    shift = -(side * distance_m) * normal
    base_a = along * u + shift
    base_b = base_a - (a - b)
    depths = cfg.test_points.depths
    layout = TestPointLayout.from_pairs(np.column_stack([np.array([base_a, base_b]), depths]))
    return dataclasses.replace(cfg, test_points=layout)


@dataclass(frozen=True, slots=True)
class Sweep:
    """One of the thesis's swept experiments.

    Attributes:
        name: The CLI name.
        figure: The thesis figure it reproduces.
        x_label: What is swept, with unit.
        values: Default swept values.
        apply: Builds the setting for one swept value.
        defaults: Setting fields the experiment changes from the study defaults.
        swept_field: The setting field each value replaces (``None`` when the
            sweep reshapes the TP layout instead, which stays the user's to set).
    """

    name: str
    figure: str
    x_label: str
    values: tuple[float, ...]
    apply: Callable[[StudyConfig, float], StudyConfig]
    defaults: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    swept_field: str | None = None


def _transit(cfg: StudyConfig, x: float) -> StudyConfig:
    return dataclasses.replace(cfg, transit_time_s=validate.non_negative("transit time", x, "s"))


def _range_error(cfg: StudyConfig, x: float) -> StudyConfig:
    return dataclasses.replace(cfg, max_spurious_m=validate.non_negative("max ranging error", x, "m"))


SWEEPS: dict[str, Sweep] = {
    s.name: s
    for s in (
        Sweep(
            "transit-time", "Fig. 47", "time between TPs (s)", tuple(range(0, 1001, 100)), _transit,
            swept_field="transit_time_s",
        ),
        Sweep("baseline-length", "Fig. 49", "baseline length (m)", tuple(range(50, 801, 50)), with_baseline_length),
        Sweep(
            "baseline-distance", "Fig. 51", "LV distance from baseline (m)",
            (0, 10, 25, 50, 100, 150, 200, 300, 400, 600, 800, 1000, 1200, 1600, 2000),
            with_baseline_distance,
        ),
        Sweep(
            "range-errors", "Fig. 52", "maximum ranging error (m)", tuple(range(0, 21, 2)), _range_error,
            {"p_spurious": 0.4, "iterations": 1000}, "max_spurious_m",
        ),
    )
}  # fmt: skip

#: The single run of Figs. 53-56: the optimal settings with the worst biases.
SINGLE_RUN_DEFAULTS: Mapping[str, Any] = {
    "lv_bias_deg": -3.0,
    "fv_bias_deg": 3.0,
    "heading_deg": 90.0,
}


def _float_bits(x: float) -> int:
    return int(struct.unpack("<Q", struct.pack("<d", x))[0])


def _point(job: tuple[StudyConfig, float, int]) -> dict[str, float]:
    """One swept value's summary; a module-level function so a process pool or Ray can run it."""
    cfg, x, seed = job
    # The value's own stream, from the base seed and the value's bits alone.
    gen = np.random.default_rng([seed, _float_bits(x)])
    return run_study(cfg, gen).summary(x)


def run_sweep(
    sweep: Sweep,
    base: StudyConfig,
    values: Sequence[float] | None = None,
    on_point: Callable[[int, int], None] | None = None,
    parallel: ParallelConfig = SERIAL,
) -> list[dict[str, float]]:
    """Run an experiment: one study setting per swept value.

    Each value draws from its own generator, seeded by ``base.seed`` and the
    value's own bits, so a value's numbers do not depend on which other values
    are swept, in what order, or on which executor: the values are the units
    ``parallel`` spreads over its workers, and every executor gives the same
    numbers.

    Args:
        sweep: The experiment.
        base: The setting the sweep varies.
        values: Swept values (default: the experiment's).
        on_point: Called with ``(done, total)`` after each value (for progress bars).
        parallel: Where the values run (default: in this process).

    Returns:
        One summary per value (see :meth:`StudyResult.summary`), in the values' order.
    """
    xs = [float(x) for x in (sweep.values if values is None else values)]
    if not xs:
        raise ConfigError(f"the {sweep.name} sweep got no values; give --values 'a,b,...'")
    validate.int_at_least("the number of --values", len(xs), 1, limits.SWEEP_VALUES)
    # Settings are built (and checked) here, so a bad value fails before any work starts.
    jobs = [(sweep.apply(base, x), x, base.seed) for x in xs]
    return parallel.map(_point, jobs, on_point)

"""The calibration loop: Förstner steps on the solved batch graph until its noise models stop moving.

One iteration linearises the graph at its solution, finds every group's
redundancy and weighted square sum (:mod:`.redundancy`), pools the weak groups
and steps every pool's variance factor within its bounds (:mod:`.pooling`) and
every vehicle's odometry scale (:mod:`.scale`), then re-noises the graph's
factors in place (:meth:`~coopnav.estimators.graph.core.PoseGraph.renoise`: the
factors made again from their stored terms) and solves it from the previous
solution. The log is read, the checkpoints solved and the branches searched
once, in the first build; the branch found there is kept by the warm starts,
and the pair graph (:meth:`~coopnav.estimators.graph.pair.PairGraph.finalize`,
which runs this loop when its config says ``calibrate="auto"``) checks it once
more under the calibrated noise.
The loop stops once every stepped factor moves by less than
:data:`~.pooling.TOLERANCE_SE` of its own standard error and every scale step
is as short.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.calibrate.pooling import Pool, group_value, pools, stepped, with_values
from coopnav.estimators.graph.calibrate.redundancy import Components, Method, kernel_consistency, variance_components
from coopnav.estimators.graph.calibrate.scale import scale_steps
from coopnav.estimators.graph.config import Calibrate, GraphConfig
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.factors import link_name
from coopnav.estimators.graph.terms import RangeTerm

#: Each vehicle's odometry scale estimate is named this prefix and the vehicle.
SCALE_ESTIMATE = "odometry_scale."
#: The fixed point is linear; the factors come within 0.1 SE in 5-10 iterations on the benchmark logs.
MAX_ITERATIONS = 20


@dataclass(frozen=True, slots=True)
class Estimate:
    """One calibrated value.

    Attributes:
        value: The value (a noise parameter in its config unit, or a scale error).
        sigma: Its standard error.
        factor: Variance factor against the starting value (``(value / start)^2``; 1 for a scale).
        factor_sigma: The factor's standard error, ``factor * sqrt(2 / redundancy)``.
        redundancy: The redundancy of its pool at the last solution.
        calibrated: Whether its pool reached the redundancy bound and was stepped.
        pool: The pool whose factor it took (its own group's name when alone).
        bounded: Whether it ended at its bound (:data:`~.pooling.MAX_CHANGE` from its start).
    """

    value: float
    sigma: float
    factor: float
    factor_sigma: float
    redundancy: float
    calibrated: bool
    pool: str = ""
    bounded: bool = False


@dataclass(frozen=True, slots=True)
class Calibration:
    """The calibrated noise models.

    Attributes:
        config: The calibrated config (``calibrate="off"``: using it reproduces the solution).
        estimates: ``"odometry.<vehicle>.along|cross|heading"``, ``"odometry_scale.<vehicle>"``
            and ``"range_sigma.<link>"`` -> the estimate.
        iterations: Solutions made.
        converged: Whether every factor came within the tolerance.
        rows: ``m``, rows of the last linearisation.
        unknowns: ``n``.
        redundancy: Sum of every row's redundancy (``m - n`` when exact).
        method: How the hat matrix's diagonal was found.
        graph: The solved graph under the calibrated config
            (:func:`~coopnav.estimators.graph.pair.calibrate_log`: the pair graph), if kept.
    """

    config: GraphConfig
    estimates: Mapping[str, Estimate]
    iterations: int
    converged: bool
    rows: int
    unknowns: int
    redundancy: float
    method: Method
    graph: Any = field(default=None, compare=False)

    def odometry_scales(self) -> dict[str, tuple[float, float]]:
        """Vehicle -> its calibrated odometry scale error and one-sigma (the ``odometry_scale.*`` estimates)."""
        return {n.removeprefix(SCALE_ESTIMATE): (e.value, e.sigma)
                for n, e in self.estimates.items() if n.startswith(SCALE_ESTIMATE)}  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        """Plain numbers for a JSON report."""
        return {"iterations": self.iterations, "converged": self.converged, "rows": self.rows,
                "unknowns": self.unknowns, "redundancy": self.redundancy, "method": self.method,
                "estimates": {k: dataclasses.asdict(e) for k, e in self.estimates.items()}}  # fmt: skip


def _range_sigmas(core: PoseGraph, cfg: GraphConfig) -> dict[str, float]:
    """Per link ``range.<link>`` the RMS of its ranges' sigmas (the calibration's starting value)."""
    squares: dict[str, list[float]] = {}
    for term in core.terms:
        if isinstance(term, RangeTerm):
            squares.setdefault(link_name(*term.ends), []).append(cfg.range_sigma(term.ends, term.stated_m) ** 2)
    return {f"range.{k}": math.sqrt(float(np.mean(v))) for k, v in squares.items()}


def calibrate(
    core: PoseGraph, *, noise: bool = True, max_iterations: int = MAX_ITERATIONS, seed: int = 0
) -> Calibration:
    """Calibrate the noise models of a solved batch graph from its own residuals (module docstring).

    Args:
        core: The solved batch graph (every record in, finalised); re-noised in place.
        noise: Calibrate the noise models (``False``: only the odometry scales, the noise
            held as configured).
        max_iterations: Most solutions made.
        seed: The Hutchinson probes' seed.

    Returns:
        The calibration; its config has ``calibrate="off"``.

    Raises:
        EstimatorError: If the graph has no odometry or range factor, is not batch, or
            ``max_iterations < 1``.
    """
    if core.config.solver.mode != "batch":
        raise EstimatorError(f"calibration needs solver.mode='batch', not {core.config.solver.mode!r}; use fg-batch")
    if max_iterations < 1:
        raise EstimatorError(f"max_iterations={max_iterations}: calibration needs at least 1")
    start = _range_sigmas(core, core.config)
    cfg = with_values(dataclasses.replace(core.config, calibrate="off"), start)
    kappa = kernel_consistency(cfg.robust)
    values = core.solution()
    converged = False
    iterations = 0
    pooled: list[Pool] = []
    engaged: set[str] = set()
    while not converged and iterations < max_iterations:
        iterations += 1
        comps = variance_components(core, values, kappa, seed)
        start = {g: start.get(g, group_value(cfg, g)) for g in comps.groups}
        steps = scale_steps(core, values, comps)
        pooled = pools(comps, engaged) if noise else []
        engaged |= {p.name for p in pooled if p.stepped}
        cfg, converged = stepped(cfg, start, pooled, steps)
        core.renoise(cfg)
        values = core.solution()
    estimates = _estimates(cfg, comps, pooled, steps, start)
    return Calibration(cfg, estimates, iterations, converged, int(comps.redundancy.size), comps.unknowns,
                       float(comps.redundancy.sum()), comps.method)  # fmt: skip


def _estimates(
    cfg: GraphConfig, comps: Components, pooled: list[Pool], steps: Mapping[str, tuple[float, float, float]],
    start: Mapping[str, float],
) -> dict[str, Estimate]:  # fmt: skip
    out: dict[str, Estimate] = {}
    pool_of = {g: p for p in pooled for g in p.members}
    for name in comps.groups:
        value = group_value(cfg, name)
        pool = pool_of.get(name)
        r = pool.redundancy if pool is not None else comps.group_redundancy[name]
        rel = math.sqrt(2.0 / r) if r > 0 else math.inf
        first = start[name]
        factor = (value / first) ** 2 if first else 1.0
        key = f"range_sigma.{name.removeprefix('range.')}" if name.startswith("range.") else name
        calibrated = pool is not None and pool.stepped and pool.calibrated
        at_bound = bool(first) and not math.isclose(factor, 1.0) and abs(math.log10(factor)) >= 4.0 - 1e-9
        # value is proportional to sqrt(f): its relative error is half the factor's.
        out[key] = Estimate(value, value * rel / 2.0, factor, factor * rel, r, calibrated,
                            pool.name if pool is not None else name, at_bound)  # fmt: skip
    for vehicle, (_, sigma_c, _) in steps.items():
        s = cfg.scale_of(vehicle)
        # s = 1/c - 1: ds = dc / c^2 = dc (1 + s)^2.
        name = SCALE_ESTIMATE + vehicle
        out[name] = Estimate(s, sigma_c * (1.0 + s) ** 2, 1.0, 0.0, math.nan, True, name)
    return out


def with_calibrate(config: object, calibrate: Calibrate | None) -> object:
    """An estimator's config with ``calibrate`` over its own (only a graph's config has one).

    Args:
        config: Any registered estimator's resolved config.
        calibrate: ``"auto"`` or ``"off"``, or ``None`` to keep the config's own.

    Returns:
        The config to run with.
    """
    if calibrate is None or not isinstance(config, GraphConfig):
        return config
    return dataclasses.replace(config, calibrate=calibrate)

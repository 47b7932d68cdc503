"""Which groups share one variance factor, and the bounded step of every calibrated value.

Pooling. A group's Förstner factor has standard error ``sqrt(2 / r_g)``; a sigma is
``sqrt(f)`` times the configured one, so its relative error is half that. A
group stands alone when its sigma is known to :data:`SIGMA_ACCURACY` (25 %, one
standard error): ``sqrt(2 / r) / 2 <= 0.25``, ``r >= 8`` (:data:`MIN_REDUNDANCY`).
With ranges only between two vehicles the odometry rows have little redundancy
(0.1-7 per group at the defaults), so weaker groups are pooled, one variance factor
``sum (b^T b) / sum r`` over the pool's rows scaling each member's sigma (their
configured ratio kept). A vehicle's groups that are too weak alone go, in order,
to the first pool that reaches the bound:

1. ``odometry.<vehicle>.<along|cross|heading>``: the group alone;
2. ``odometry.<vehicle>.position``: along and across track together (both the DR
   position error per metre; heading is a walk in time, other physics);
3. ``odometry.<vehicle>``: the vehicle's weak components together;
4. ``odometry``: every vehicle's groups still weak, one factor for all.

The last pool has no coarser one to fall back on. Short of the bound it still steps
when its factor rejects the current value (``|f - 1| > 2 sqrt(2 / r)``, the data's
two-sigma verdict): at defaults ten times too small the odometry's share of the
redundancy is tiny (0.8 of 450 on the ground-robot log) and grows only once its
sigmas do, so waiting for the bound would leave it at the defaults for good. Once
stepped it steps on (``engaged``): a rejection that a later step explains away (an
odometry scale found, say) must be able to take its factor back. It is reported
calibrated only once it reaches the bound. Range links pool the same way:
each strong link alone, the weak ones together.

Bounds. One step moves a variance by at most :data:`MAX_STEP` either way (one bad
first solution cannot throw it further), and a whole calibration moves it by at
most :data:`MAX_CHANGE` either way from its starting value (a sigma 100 times up or
down: ten times beyond the issue's defaults wrong by ten). A log whose residuals
are rounding only (an exact log) therefore ends a hundred times below its stated
sigmas, not at zero: its covariance stays honest about the stated precision.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass

import numpy as np

from coopnav.estimators.graph.calibrate.redundancy import ODOMETRY_ROWS, Components
from coopnav.estimators.graph.config import MAX_ODOMETRY_SCALE, GraphConfig

#: The wanted relative accuracy (one standard error) of a sigma calibrated alone.
SIGMA_ACCURACY = 0.25
#: ``sqrt(2 / r) / 2 <= SIGMA_ACCURACY``.
MIN_REDUNDANCY = 1.0 / (2.0 * SIGMA_ACCURACY**2)
#: The last pool short of the bound steps when its factor is this many standard errors from 1.
REJECT_SE = 2.0
#: One update moves a variance by at most this factor either way.
MAX_STEP = 100.0
#: A calibration moves a variance by at most this factor either way from its start.
MAX_CHANGE = 1e4
#: Stop once every factor moves by less than this many of its own standard errors: the
#: iteration's error then adds ``sqrt(1 + 0.1^2)``, half a percent, to the statistical one.
TOLERANCE_SE = 0.1
#: The odometry rows of the DR position error per metre (pooled together before heading joins them).
POSITION_ROWS = ("along", "cross")
FIELDS = {"along": "along_sigma_frac", "cross": "cross_sigma_frac", "heading": "heading_walk_deg_per_sqrt_h"}


@dataclass(frozen=True, slots=True)
class Pool:
    """Groups sharing one variance factor.

    Attributes:
        name: The pool (a group's own name, ``odometry.<vehicle>``, ``odometry``, ``range``).
        members: Its groups.
        redundancy: Their summed redundancy.
        factor: ``sum (b^T b) / sum r``.
        stepped: Whether the factor is applied this iteration.
        sums: Each member's ``b^T b`` (in ``members``' order).
    """

    name: str
    members: tuple[str, ...]
    redundancy: float
    factor: float
    stepped: bool
    sums: tuple[float, ...]

    @property
    def se(self) -> float:
        """The factor's standard error ``sqrt(2 / r)``."""
        return math.sqrt(2.0 / self.redundancy) if self.redundancy > 0 else math.inf

    @property
    def calibrated(self) -> bool:
        """Whether the redundancy reaches :data:`MIN_REDUNDANCY`."""
        return self.redundancy >= MIN_REDUNDANCY


def _pool(comps: Components, name: str, members: list[str], last: bool, engaged: Collection[str] = ()) -> Pool:
    r = sum(comps.group_redundancy[g] for g in members)
    f = sum(comps.sums[g] for g in members) / r if r > 0 else 1.0
    strong = r >= MIN_REDUNDANCY
    rejects = r > 0 and abs(f - 1.0) > REJECT_SE * math.sqrt(2.0 / r)
    sums = tuple(comps.sums[g] for g in members)
    return Pool(name, tuple(members), r, f, strong or (last and (rejects or name in engaged)), sums)


def _vehicle_pools(comps: Components, vehicle: str, groups: list[str]) -> tuple[list[Pool], list[str]]:
    """A vehicle's pools (levels 1-3 of the module docstring) and the groups too weak for any."""
    r = comps.group_redundancy
    strong = [g for g in groups if r[g] >= MIN_REDUNDANCY]
    out = [_pool(comps, g, [g], last=False) for g in strong]
    position = [g for g in groups if g not in strong and g.split(".")[2] in POSITION_ROWS]
    if len(position) > 1 and sum(r[g] for g in position) >= MIN_REDUNDANCY:
        out.append(_pool(comps, f"odometry.{vehicle}.position", position, last=False))
    weak = [g for g in groups if g not in strong and not any(g in p.members for p in out)]
    if weak and sum(r[g] for g in weak) >= MIN_REDUNDANCY:
        return [*out, _pool(comps, f"odometry.{vehicle}", weak, last=False)], []
    return out, weak


def pools(comps: Components, engaged: Collection[str] = ()) -> list[Pool]:
    """Every group in one pool (module docstring).

    Args:
        comps: The components at the current solution.
        engaged: Last pools stepped before: they step on (the loop's memory).

    Returns:
        The pools.
    """
    r = comps.group_redundancy
    by_vehicle: dict[str, list[str]] = {}
    links: list[str] = []
    for g in comps.groups:
        if g.startswith("odometry."):
            by_vehicle.setdefault(g.split(".")[1], []).append(g)
        else:
            links.append(g)
    out: list[Pool] = []
    weak: list[str] = []
    for vehicle, groups in by_vehicle.items():
        own, left = _vehicle_pools(comps, vehicle, groups)
        out += own
        weak += left
    if weak:
        out.append(_pool(comps, "odometry", weak, last=True, engaged=engaged))
    strong_links = [g for g in links if r[g] >= MIN_REDUNDANCY]
    out += [_pool(comps, g, [g], last=False) for g in strong_links]
    if len(strong_links) < len(links):
        out.append(_pool(comps, "range", [g for g in links if g not in strong_links], last=True, engaged=engaged))
    return out


def group_value(cfg: GraphConfig, group: str) -> float:
    """A group's current parameter: its sigma fraction, heading walk, or link sigma."""
    if group.startswith("range."):
        return float(cfg.range_sigma_by_link[group.removeprefix("range.")])
    _, vehicle, kind = group.split(".")
    return float(getattr(cfg.odometry_of(vehicle), FIELDS[kind]))


def with_values(cfg: GraphConfig, values: Mapping[str, float]) -> GraphConfig:
    """The config with some groups' parameters replaced."""
    odometry = dict(cfg.odometry_by_vehicle)
    links = dict(cfg.range_sigma_by_link)
    for group, value in values.items():
        if group.startswith("range."):
            links[group.removeprefix("range.")] = value
            continue
        _, vehicle, kind = group.split(".")
        odometry[vehicle] = dataclasses.replace(odometry.get(vehicle, cfg.odometry_of(vehicle)),
                                                **{FIELDS[kind]: value})  # fmt: skip
    return dataclasses.replace(cfg, odometry_by_vehicle=odometry, range_sigma_by_link=links)


def bounded(value: float, factor: float, start: float) -> tuple[float, bool]:
    """``value * sqrt(factor)`` with the step and the total change bounded; whether at a bound."""
    step = float(np.clip(factor, 1.0 / MAX_STEP, MAX_STEP))
    low, high = start / math.sqrt(MAX_CHANGE), start * math.sqrt(MAX_CHANGE)
    new = float(np.clip(value * math.sqrt(step), low, high))
    return new, new in (low, high)


def stepped(
    cfg: GraphConfig, start: Mapping[str, float], pooled: list[Pool], steps: Mapping[str, tuple[float, float, float]]
) -> tuple[GraphConfig, bool]:
    """The config with every stepped pool's factor and every scale step applied; whether converged.

    Converged: every stepped pool's factor within :data:`TOLERANCE_SE` of its standard
    error from 1 (or its members held at a bound), and every scale step as short.
    """
    converged = True
    values: dict[str, float] = {}
    for pool in pooled:
        if not pool.stepped:
            continue
        held = True
        for g, target in _pool_targets(cfg, start, pool).items():
            old = group_value(cfg, g)
            values[g], at_bound = bounded(old, (target / old) ** 2, start[g])
            held &= at_bound
        converged &= abs(pool.factor - 1.0) <= TOLERANCE_SE * pool.se or held
    new = with_values(cfg, values)
    scales = dict(cfg.odometry_scale)
    for vehicle, (dc, _, length) in steps.items():
        c = 1.0 / (1.0 + cfg.scale_of(vehicle))
        scales[vehicle] = float(np.clip(1.0 / (c + dc) - 1.0, -MAX_ODOMETRY_SCALE, MAX_ODOMETRY_SCALE))
        converged &= length <= TOLERANCE_SE
    return dataclasses.replace(new, odometry_scale=scales), converged


def _pool_targets(cfg: GraphConfig, start: Mapping[str, float], pool: Pool) -> dict[str, float]:
    """Each member's value under the pool's one factor, taken against the members' starting values.

    Each member's square sum is re-weighted from its current sigma to its starting one,
    ``phi = sum_g (b^T b)_g (v_g / v0_g)^2 / sum r``, and every member goes to ``v0_g sqrt(phi)``:
    the configured ratio between the members, whatever each did before. A group that stood
    alone (or in another pool) in earlier iterations otherwise carried its own drift into the
    pool, and the final values depended on the order pools formed in. A pool of one is the
    plain step ``v sqrt(f)``. A zero value (a zero heading walk) stays zero.
    """
    moving = [(g, s) for g, s in zip(pool.members, pool.sums, strict=True) if group_value(cfg, g) > 0.0]
    if pool.redundancy <= 0.0:
        return {g: group_value(cfg, g) for g, _ in moving}
    phi = sum(s * (group_value(cfg, g) / start[g]) ** 2 for g, s in moving) / pool.redundancy
    return {g: start[g] * math.sqrt(phi) for g, _ in moving}


def odometry_groups(vehicles: list[str]) -> list[str]:
    """The odometry groups of some vehicles."""
    return [f"odometry.{v}.{k}" for v in vehicles for k in ODOMETRY_ROWS]

"""Self-calibrating noise models: variance component estimation (Helmert / Förstner) on the solved graph.

Groups of rows share one unknown variance factor ``f_g`` (their sigmas are
``sqrt(f_g)`` times the configured ones): per vehicle the odometry rows along
track, across track and of heading (a ``BetweenFactorPose2`` is body-frame
``(x, y, theta)``), and per link the range rows. Priors (origins, beacons, range
unknowns) are not calibrated: their rows stay in the system but in no group.

One linearisation at the solution gives the whitened Jacobian ``A`` (m x n) and
residuals ``b``. The hat matrix ``H = A (A^T A)^-1 A^T`` has ``trace H = n``; each
row's redundancy is ``r_i = 1 - H_ii`` and a group's ``r_g = sum r_i`` (so every
row's redundancy sums to ``m - n``). Förstner's update is ``f_g = (b^T b)_g / r_g``:
at the right sigmas ``E[(b^T b)_g] = r_g``. ``H_ii`` is exact (GTSAM's Bayes-tree
marginals) up to :data:`EXACT_MAX_FACTORS` factors, else estimated by Hutchinson
probes with a sparse LU of ``A^T A`` (:func:`hat_diagonal`). The
graph is re-solved with the rescaled sigmas and the update repeated until every
factor moves by less than :data:`TOLERANCE_SE` of its own standard error
``sqrt(2 / r_g)``.

Robust kernels. GTSAM linearises a robust factor with its weight ``w(u)`` at the
whitened error ``u`` folded into its row (``sqrt(w)`` times ``A`` and ``b``), as the
solver's last iteration saw it. Here that weight is held fixed (the iteratively
reweighted view): the hat matrix uses the weighted rows, and ``(b^T b)_g`` is
``sum w u^2``. For Gaussian inliers that sum's expectation is ``kappa r_g`` with
``kappa = E[w(u) u^2]`` over a standard normal (:func:`kernel_consistency`;
Cauchy at 2.385: 0.77), so ``f_g = (b^T b)_g / (kappa r_g)``. An outlier adds at
most the kernel's bound (Cauchy: ``k^2``) to the sum, so spurious ranges inflate
a link's sigma boundedly, not without limit as in least squares.

Odometry scale. A vehicle's factors hold its DR increments times ``c = 1 / (1 + s)``.
The weighted least-squares fit of the solved increments (along and across track)
against the DR ones gives the alternating update ``dc = u^T b / u^T u``, with ``u``
the whitened DR translations. Holding the poses fixed, that step is too short by
how much of ``u`` the poses absorb, so it is taken through the hat matrix:
``dc = u^T (I - H) b / u^T (I - H) u``, the joint Gauss-Newton step of poses and
``c`` (one more solve per vehicle); ``1 / u^T (I - H) u`` is ``c``'s variance. Every
vehicle's ``c`` is stepped jointly (:func:`scale_steps`).

The loop rebuilds the graph from the records each iteration (``build``): the
simplest route that makes the calibrated config reproduce the calibrated
solution exactly (every factor made the same way, including Python range
factors, which cannot be re-noised in place).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gtsam
import numpy as np
import scipy.integrate
import scipy.sparse
import scipy.sparse.linalg

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.config import MAX_ODOMETRY_SCALE, GraphConfig
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.factors import MIN_SIGMA_M, link_name
from coopnav.estimators.graph.pair import PairGraph
from coopnav.estimators.parts import RobustKernel
from coopnav.frames import FloatArray
from coopnav.messages import Message

Method = Literal["exact", "hutchinson"]
#: Exact hat diagonals up to this many factors: one Bayes-tree query each, about 1 ms (a
#: 4 h AUV log's graph in some 10 s); Hutchinson probes beyond.
EXACT_MAX_FACTORS = 10_000
#: Hutchinson: the probes' own error in ``r_g`` is at most this fraction of the VCE's standard
#: error, which then grows by ``sqrt(1 + 0.25^2)``: 3 %.
PROBE_FRACTION = 0.25
#: Hutchinson: probes for the first estimate of each group's sums, and the most ever run.
FIRST_PROBES = 32
MAX_PROBES = 1024
#: Stop once every factor moves by less than this many of its own standard errors: the
#: iteration's error then adds ``sqrt(1 + 0.1^2)``, half a percent, to the statistical one.
TOLERANCE_SE = 0.1
#: The fixed point is linear; the factors come within 0.1 SE in 5-10 iterations on the benchmark logs.
MAX_ITERATIONS = 20
#: A group is calibrated only if its factor is known to +-50 % (one sigma): ``sqrt(2 / r) <= 0.5``.
MIN_REDUNDANCY = 8.0
#: One update moves a sigma by at most a factor of 10 either way (the issue's range of
#: wrong defaults, in one step), so one bad first solution cannot throw it further.
MAX_STEP = 100.0
#: Floors of the calibrated values: a millimetre of range, 1 cm per km of odometry, a
#: thousandth of the AUV default heading walk (an exact log drives them here).
MIN_FRAC = 1e-5
MIN_WALK_DEG_PER_SQRT_H = 1e-3
_ODOMETRY_ROWS = ("along", "cross", "heading")  # BetweenFactorPose2's body-frame (x, y, theta)
_FIELDS = {"along": "along_sigma_frac", "cross": "cross_sigma_frac", "heading": "heading_walk_deg_per_sqrt_h"}
_FLOORS = {"along": MIN_FRAC, "cross": MIN_FRAC, "heading": MIN_WALK_DEG_PER_SQRT_H}
#: The step of the central difference in the odometry multiplier c (near 1): about the cube
#: root of the float epsilon, where truncation and rounding errors balance.
_DC = 1e-5
_RANGE_TYPES = (gtsam.RangeFactorPose2, gtsam.RangeFactor2D, gtsam.RangeFactorWithTransformBias2D, gtsam.CustomFactor)


@dataclass(frozen=True, slots=True)
class Estimate:
    """One calibrated value.

    Attributes:
        value: The value (a noise parameter in its config unit, or a scale error).
        sigma: Its standard error.
        factor: Variance factor against the starting value (``(value / start)^2``; 1 for a scale).
        factor_sigma: The factor's standard error, ``factor * sqrt(2 / redundancy)``.
        redundancy: The group's redundancy ``r_g`` at the last solution.
        calibrated: Whether it was calibrated (``False``: too little redundancy, left as given).
    """

    value: float
    sigma: float
    factor: float
    factor_sigma: float
    redundancy: float
    calibrated: bool


@dataclass(frozen=True, slots=True)
class Components:
    """One variance-component step at one solution.

    Attributes:
        redundancy: Each row's ``r_i = 1 - H_ii``.
        squares: Each row's whitened squared residual ``b_i^2``.
        groups: Group name -> its rows' indices.
        factors: Group name -> the update ``f_g``.
        group_redundancy: Group name -> ``r_g``.
        unknowns: ``n``, the columns of ``A``.
        method: How ``H_ii`` was found.
        solve: ``x -> (A^T A)^-1 x``, for the scale step.
        jacobian: ``A`` (sparse).
        residuals: ``b``.
    """

    redundancy: FloatArray
    squares: FloatArray
    groups: Mapping[str, FloatArray]
    factors: Mapping[str, float]
    group_redundancy: Mapping[str, float]
    unknowns: int
    method: Method
    solve: Callable[[FloatArray], FloatArray]
    jacobian: Any
    residuals: FloatArray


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
    """

    config: GraphConfig
    estimates: Mapping[str, Estimate]
    iterations: int
    converged: bool
    rows: int
    unknowns: int
    redundancy: float
    method: Method

    def as_dict(self) -> dict[str, Any]:
        """Plain numbers for a JSON report."""
        return {"iterations": self.iterations, "converged": self.converged, "rows": self.rows,
                "unknowns": self.unknowns, "redundancy": self.redundancy, "method": self.method,
                "estimates": {k: dataclasses.asdict(e) for k, e in self.estimates.items()}}  # fmt: skip


def kernel_consistency(robust: RobustKernel) -> float:
    """``kappa = E[w(u) u^2]`` for a standard normal ``u``: what a robust weighted square expects.

    Args:
        robust: The kernel on the whitened error.

    Returns:
        ``kappa`` (1 without a kernel).
    """
    k = robust.k
    weights: dict[str, Callable[[float], float]] = {
        "none": lambda u: 1.0,
        "huber": lambda u: min(1.0, k / abs(u)) if u else 1.0,
        "cauchy": lambda u: 1.0 / (1.0 + (u / k) ** 2),
        "tukey": lambda u: (1.0 - (u / k) ** 2) ** 2 if abs(u) <= k else 0.0,
    }
    weight = weights[robust.kind]
    density = 1.0 / math.sqrt(2.0 * math.pi)
    value, _ = scipy.integrate.quad(lambda u: weight(u) * u * u * density * math.exp(-u * u / 2), -np.inf, np.inf)
    return float(value)


def _jacobian(linear: gtsam.GaussianFactorGraph, values: gtsam.Values) -> tuple[Any, FloatArray, list[int]]:
    """The whitened ``A`` (sparse CSR), ``b`` and each factor's first row (rows follow factor order)."""
    dims = [linear.at(i).jacobian()[1].size for i in range(linear.size())]
    starts = np.concatenate([[0], np.cumsum(dims)]).astype(int)
    m, n = int(starts[-1]), int(values.dim())
    triplets = np.asarray(linear.sparseJacobian_())
    rows, cols, vals = triplets[0].astype(int) - 1, triplets[1].astype(int) - 1, triplets[2]
    in_a = cols < n
    a = scipy.sparse.csr_matrix((vals[in_a], (rows[in_a], cols[in_a])), shape=(m, n))
    b = np.zeros(m)
    np.add.at(b, rows[~in_a], vals[~in_a])
    return a, b, starts.tolist()


def hat_diagonal(
    linear: gtsam.GaussianFactorGraph, a: Any, groups: Mapping[str, FloatArray], seed: int = 0
) -> tuple[FloatArray, Method, Callable[[FloatArray], FloatArray]]:
    """``H_ii`` of ``H = A (A^T A)^-1 A^T``, and ``x -> (A^T A)^-1 x``.

    Exact up to :data:`EXACT_MAX_FACTORS` factors: each factor's rows ``A_f`` give
    ``diag(A_f C_f A_f^T)`` with ``C_f`` the joint marginal covariance of its
    variables from GTSAM's Bayes tree (a METIS ordering, as the batch solver's
    covariances). Beyond, Hutchinson's estimate ``mean(z * H z)`` over Rademacher
    probes ``z``: per probe the variance of a group's sum ``p_g = sum H_ii`` is at
    most ``2 sum_i (H^2)_ii = 2 p_g`` (``H`` is idempotent), so after ``N`` probes
    ``sd(r_g) <= sqrt(2 p_g / N)``. Asking that to be :data:`PROBE_FRACTION` (``e``) of
    the VCE's own standard error of ``r_g``, ``r_g sqrt(2 / r_g)``, gives
    ``N >= p_g / (e^2 r_g)``, taken over the groups from a first :data:`FIRST_PROBES`.

    Args:
        linear: The linearised graph (its factors give the rows, in order).
        a: Its whitened Jacobian (sparse, m x n, full column rank).
        groups: Group -> rows (the probe count serves each).
        seed: The probes' seed (the estimate is reproducible).

    Returns:
        ``(H_ii, method, solve)``.
    """
    m = a.shape[0]
    lu = scipy.sparse.linalg.splu((a.T @ a).tocsc(), permc_spec="MMD_AT_PLUS_A")

    def solve(x: FloatArray) -> FloatArray:
        return np.asarray(lu.solve(x))

    if linear.size() <= EXACT_MAX_FACTORS:
        tree = linear.eliminateMultifrontal(gtsam.Ordering.OrderingType.METIS)
        h = np.empty(m)
        row = 0
        for i in range(linear.size()):
            factor = linear.at(i)
            block, _ = factor.jacobian()
            keys = list(factor.keys())
            cov = tree.jointMarginalCovariance(keys).fullMatrix() if len(keys) > 1 else tree.marginalCovariance(keys[0])
            h[row : row + block.shape[0]] = np.einsum("ij,jk,ik->i", block, np.asarray(cov), block)
            row += block.shape[0]
        return h, "exact", solve
    rng = np.random.default_rng(seed)

    def probe(count: int) -> FloatArray:
        z = rng.choice([-1.0, 1.0], size=(m, count))
        return np.asarray(z * (a @ solve(np.asarray(a.T @ z))))

    samples = probe(FIRST_PROBES)
    need = FIRST_PROBES
    for rows in groups.values():
        p = float(np.clip(samples[rows].mean(axis=1).sum(), 0.0, rows.size))
        r = max(rows.size - p, 1.0)
        need = max(need, math.ceil(p / (PROBE_FRACTION**2 * r)))
    need = min(need, MAX_PROBES)
    if need > FIRST_PROBES:
        samples = np.hstack([samples, probe(need - FIRST_PROBES)])
    return np.clip(samples.mean(axis=1), 0.0, 1.0), "hutchinson", solve


def _names(core: PoseGraph) -> tuple[dict[int, tuple[str, int]], dict[int, str]]:
    """Pose key -> (vehicle, index in its chain); static key -> its name."""
    poses = {k: (v, i) for v, c in core.chains.items() for i, k in enumerate(c.keys)}
    statics = {k: n for n, k in core._static.items()}  # the core's own registry of names
    return poses, statics


def row_groups(core: PoseGraph, graph: gtsam.NonlinearFactorGraph, starts: Sequence[int]) -> dict[str, FloatArray]:
    """Each group's rows: ``odometry.<vehicle>.<along|cross|heading>`` and ``range.<link>``.

    Args:
        core: The graph's core (names of its keys).
        graph: Its factors, in the order of the linearisation's rows.
        starts: Each factor's first row.

    Returns:
        Group -> row indices (priors are in none).
    """
    poses, statics = _names(core)
    rows: dict[str, list[int]] = {}
    for i in range(graph.size()):
        f = graph.at(i)
        keys = list(f.keys())
        if isinstance(f, gtsam.BetweenFactorPose2):
            vehicle = poses[keys[0]][0]
            for j, kind in enumerate(_ODOMETRY_ROWS):
                rows.setdefault(f"odometry.{vehicle}.{kind}", []).append(starts[i] + j)
        elif isinstance(f, _RANGE_TYPES):
            ends = [poses[k][0] if k in poses else statics[k] for k in keys[:2]]
            rows.setdefault(f"range.{link_name(*ends)}", []).append(starts[i])
    return {g: np.asarray(r, dtype=int) for g, r in rows.items()}


def variance_components(core: PoseGraph, values: gtsam.Values, kappa: float = 1.0, seed: int = 0) -> Components:
    """One Förstner step at a solution: each group's redundancy and variance factor.

    Args:
        core: The solved graph's core.
        values: Its solution.
        kappa: The range rows' robust consistency (:func:`kernel_consistency`).
        seed: The Hutchinson probes' seed.

    Returns:
        The components.

    Raises:
        EstimatorError: If the graph has no rows to calibrate.
    """
    graph = core.factors()
    linear = graph.linearize(values)
    a, b, starts = _jacobian(linear, values)
    groups = row_groups(core, graph, starts)
    if not groups:
        raise EstimatorError("calibration: the graph has no odometry or range factor; add ranges first")
    h, method, solve = hat_diagonal(linear, a, groups, seed)
    redundancy, squares = 1.0 - h, b * b
    factors: dict[str, float] = {}
    group_r: dict[str, float] = {}
    for name, rows in groups.items():
        group_r[name] = float(redundancy[rows].sum())
        k = kappa if name.startswith("range.") else 1.0
        factors[name] = float(squares[rows].sum() / (k * group_r[name])) if group_r[name] > 0 else 1.0
    return Components(redundancy, squares, groups, factors, group_r, a.shape[1], method, solve, a, b)


def scale_steps(core: PoseGraph, values: gtsam.Values, comps: Components) -> dict[str, tuple[float, float, float]]:
    """Per vehicle the joint Gauss-Newton step of its odometry multiplier ``c`` and ``c``'s sigma.

    See the module docstring: with ``U`` the vehicles' columns, ``dc = (U^T (I - H) U)^-1
    U^T (I - H) b``, whose inverse is the multipliers' covariance.

    Args:
        core: The solved graph's core.
        values: Its solution.
        comps: The components at that solution.

    Returns:
        Vehicle -> ``(dc, sigma_c, the whole step's length in standard errors)``.
    """
    graph = core.factors()
    poses, _ = _names(core)
    starts = np.concatenate([[0], np.cumsum([graph.at(i).dim() for i in range(graph.size())])]).astype(int)
    columns: dict[str, FloatArray] = {}
    for i in range(graph.size()):
        f = graph.at(i)
        if not isinstance(f, gtsam.BetweenFactorPose2):
            continue
        vehicle = poses[f.keys()[0]][0]
        c = 1.0 / (1.0 + core.config.scale_of(vehicle))
        m = f.measured()
        u = columns.setdefault(vehicle, np.zeros(comps.residuals.size))
        # The whitened error's derivative in c, by central differences: the measured
        # increment is c times the DR one, and its error lives in the measured end's frame.
        e = [
            gtsam.BetweenFactorPose2(f.keys()[0], f.keys()[1], gtsam.Pose2(m.x() * k, m.y() * k, m.theta()),
                                     f.noiseModel()).whitenedError(values)
            for k in (1.0 + _DC / c, 1.0 - _DC / c)
        ]  # fmt: skip
        u[starts[i] : starts[i] + 3] = (e[0] - e[1]) / (2.0 * _DC)
    if not columns:
        return {}
    a, b = comps.jacobian, comps.residuals
    u = np.stack(list(columns.values()), axis=1)
    projected = u - a @ comps.solve(np.asarray(a.T @ u))  # (I - H) U
    # One joint step for every vehicle: ranges see the vehicles' relative drift, so their
    # scales are strongly correlated, and separate steps would each take the whole correction.
    info = u.T @ projected
    cov = np.linalg.inv(info)
    dc = cov @ (projected.T @ b)
    # The step's length in its own standard errors (Mahalanobis): the convergence test.
    length = math.sqrt(max(float(dc @ info @ dc), 0.0))
    return {v: (float(dc[i]), math.sqrt(float(cov[i, i])), length) for i, v in enumerate(columns)}


def _sigmas(f: Any) -> FloatArray:
    noise = f.noiseModel()
    base = noise.noise() if isinstance(noise, gtsam.noiseModel.Robust) else noise
    return np.asarray(base.sigmas(), dtype=np.float64)


def _range_sigmas(core: PoseGraph) -> dict[str, float]:
    """Per link the RMS of its range factors' sigmas (the calibration's starting value)."""
    graph = core.factors()
    poses, statics = _names(core)
    squares: dict[str, list[float]] = {}
    for i in range(graph.size()):
        f = graph.at(i)
        if isinstance(f, _RANGE_TYPES):
            ends = [poses[k][0] if k in poses else statics[k] for k in list(f.keys())[:2]]
            squares.setdefault(link_name(*ends), []).append(float(_sigmas(f)[0] ** 2))
    return {link: math.sqrt(float(np.mean(s))) for link, s in squares.items()}


def _step(f: float) -> float:
    return float(np.clip(f, 1.0 / MAX_STEP, MAX_STEP))


def _updated(
    cfg: GraphConfig, comps: Components, steps: Mapping[str, tuple[float, float, float]], links: Mapping[str, float]
) -> tuple[GraphConfig, dict[str, float], bool]:
    """The config with every calibrated group and scale stepped; the link sigmas; whether converged."""
    converged = True
    odometry = dict(cfg.odometry_by_vehicle)
    for vehicle in {g.split(".")[1] for g in comps.groups if g.startswith("odometry.")}:
        noise = cfg.odometry_of(vehicle)
        changes: dict[str, float] = {}
        for kind in _ODOMETRY_ROWS:
            name = f"odometry.{vehicle}.{kind}"
            r, f = comps.group_redundancy[name], comps.factors[name]
            old = getattr(noise, _FIELDS[kind])
            if r < MIN_REDUNDANCY or old <= 0.0:
                continue
            new = max(old * math.sqrt(_step(f)), _FLOORS[kind])
            changes[_FIELDS[kind]] = new
            converged &= abs(f - 1.0) <= TOLERANCE_SE * math.sqrt(2.0 / r) or new == _FLOORS[kind]
        odometry[vehicle] = dataclasses.replace(noise, **changes)
    new_links = dict(links)
    for link, sigma in links.items():
        name = f"range.{link}"
        r, f = comps.group_redundancy[name], comps.factors[name]
        if r < MIN_REDUNDANCY:
            continue
        new_links[link] = max(sigma * math.sqrt(_step(f)), MIN_SIGMA_M)
        converged &= abs(f - 1.0) <= TOLERANCE_SE * math.sqrt(2.0 / r) or new_links[link] == MIN_SIGMA_M
    scales = dict(cfg.odometry_scale)
    for vehicle, (dc, _, length) in steps.items():
        c = 1.0 / (1.0 + cfg.scale_of(vehicle))
        s = float(np.clip(1.0 / (c + dc) - 1.0, -MAX_ODOMETRY_SCALE, MAX_ODOMETRY_SCALE))
        scales[vehicle] = s
        converged &= length <= TOLERANCE_SE
    new = dataclasses.replace(cfg, odometry_by_vehicle=odometry, odometry_scale=scales, range_sigma_by_link=new_links)
    return new, new_links, converged


def calibrate(
    build: Callable[[GraphConfig], PoseGraph], config: GraphConfig, *, max_iterations: int = MAX_ITERATIONS,
    seed: int = 0,
) -> Calibration:  # fmt: skip
    """Calibrate the noise models of a batch graph from its own residuals (module docstring).

    Args:
        build: Makes the solved graph of the log with a config (every record in, finalised).
        config: The starting config (its noise models are the first guess).
        max_iterations: Most solutions made.
        seed: The Hutchinson probes' seed.

    Returns:
        The calibration; its config has ``calibrate="off"``.

    Raises:
        EstimatorError: If the graph has no odometry or range factor, or the config is not batch.
    """
    if config.solver.mode != "batch":
        raise EstimatorError(f"calibration needs solver.mode='batch', not {config.solver.mode!r}; use fg-batch")
    cfg = dataclasses.replace(config, calibrate="off")
    kappa = kernel_consistency(cfg.robust)
    start: dict[str, float] = {}
    links: dict[str, float] | None = None
    comps: Components | None = None
    steps: dict[str, tuple[float, float, float]] = {}
    converged = False
    iterations = 0
    while not converged and iterations < max_iterations:
        iterations += 1
        core = build(cfg)
        if not core.chains:  # no range: nothing to calibrate (the caller reports the log's problem)
            return Calibration(cfg, {}, iterations, True, 0, 0, 0.0, "exact")
        values = core.solution()
        if links is None:
            links = _range_sigmas(core)
            cfg = dataclasses.replace(cfg, range_sigma_by_link={**links, **cfg.range_sigma_by_link})
            links = {k: cfg.range_sigma_by_link[k] for k in links}
            start = _values(cfg, links, core.chains)
        comps = variance_components(core, values, kappa, seed)
        steps = scale_steps(core, values, comps)
        cfg, links, converged = _updated(cfg, comps, steps, links)
    if comps is None or links is None:  # max_iterations < 1
        raise EstimatorError(f"max_iterations={max_iterations}: calibration needs at least 1")
    return Calibration(cfg, _estimates(cfg, comps, steps, links, start), iterations, converged,
                       int(comps.redundancy.size), comps.unknowns, float(comps.redundancy.sum()),
                       comps.method)  # fmt: skip


def _values(cfg: GraphConfig, links: Mapping[str, float], vehicles: Iterable[str]) -> dict[str, float]:
    """Every group's current parameter, by group name."""
    out = {f"range.{link}": sigma for link, sigma in links.items()}
    for vehicle in vehicles:
        noise = cfg.odometry_of(vehicle)
        out |= {f"odometry.{vehicle}.{kind}": float(getattr(noise, _FIELDS[kind])) for kind in _ODOMETRY_ROWS}
    return out


def _estimates(
    cfg: GraphConfig, comps: Components, steps: Mapping[str, tuple[float, float, float]], links: Mapping[str, float],
    start: Mapping[str, float],
) -> dict[str, Estimate]:  # fmt: skip
    out: dict[str, Estimate] = {}
    for name, rows in comps.groups.items():
        del rows
        r = comps.group_redundancy[name]
        if name.startswith("range."):
            value = links[name.removeprefix("range.")]
            key = f"range_sigma.{name.removeprefix('range.')}"
        else:
            _, vehicle, kind = name.split(".")
            value = float(getattr(cfg.odometry_of(vehicle), _FIELDS[kind]))
            key = name
        first = start.get(name, value) or value
        factor = (value / first) ** 2 if first else 1.0
        rel = math.sqrt(2.0 / r) if r > 0 else math.inf
        # value is proportional to sqrt(f): its relative error is half the factor's.
        out[key] = Estimate(value, value * rel / 2.0, factor, factor * rel, r, r >= MIN_REDUNDANCY)
    for vehicle, (_, sigma_c, _) in steps.items():
        s = cfg.scale_of(vehicle)
        # s = 1/c - 1: ds = dc / c^2 = dc (1 + s)^2.
        out[f"odometry_scale.{vehicle}"] = Estimate(s, sigma_c * (1.0 + s) ** 2, 1.0, 0.0, math.nan, True)
    return out


def pair_core(graph: PairGraph) -> PoseGraph:
    """The core of a two-vehicle graph (what :func:`calibrate` reads)."""
    return graph._core  # the view's own core: calibration reads its chains and factors


def calibrate_log(records: Iterable[Message], config: GraphConfig, **kw: Any) -> Calibration:
    """Calibrate a two-vehicle batch graph on a whole log: :func:`calibrate`, rebuilding from the records.

    Args:
        records: The log's records, in time order.
        config: The starting config (``config.pair`` names the vehicles).
        **kw: :func:`calibrate`'s options.

    Returns:
        The calibration.
    """
    stream = list(records)

    def build(cfg: GraphConfig) -> PoseGraph:
        graph = PairGraph(cfg)
        for msg in stream:
            graph.add(msg)
        graph.finalize()
        return pair_core(graph)

    return calibrate(build, config, **kw)

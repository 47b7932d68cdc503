"""Redundancy numbers and Förstner's variance factors of the groups of rows at one solution.

One linearisation at the solution gives the whitened Jacobian ``A`` (m x n) and
residuals ``b``. The hat matrix ``H = A (A^T A)^-1 A^T`` has ``trace H = n``; each
row's redundancy is ``r_i = 1 - H_ii`` and a group's ``r_g = sum r_i`` (so every
row's redundancy sums to ``m - n``). Förstner's update is ``f_g = (b^T b)_g / r_g``:
at the right sigmas ``E[(b^T b)_g] = r_g``, and its standard error is
``sqrt(2 / r_g)``. ``H_ii`` is exact (GTSAM's Bayes-tree marginals) up to
:data:`EXACT_MAX_FACTORS` factors, else estimated by Hutchinson probes with a
sparse LU of ``A^T A`` (:func:`hat_diagonal`).

Groups: per vehicle the odometry rows along track, across track and of heading
(a ``BetweenFactorPose2`` is body-frame ``(x, y, theta)``), and per link the range
rows. Priors (origins, beacons, range unknowns) stay in the system but in no group.

Robust kernels. GTSAM linearises a robust factor with its weight ``w(u)`` at the
whitened error ``u`` folded into its row (``sqrt(w)`` times ``A`` and ``b``). That
weight is held fixed (the iteratively reweighted view): the hat matrix uses the
weighted rows, and ``(b^T b)_g`` is ``sum w u^2``, whose expectation for Gaussian
inliers is ``kappa r_g`` with ``kappa = E[w(u) u^2]`` (:func:`kernel_consistency`;
Cauchy at 2.385: 0.77). An outlier adds at most the kernel's bound to the sum.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gtsam
import numpy as np
import scipy.integrate
import scipy.sparse
import scipy.sparse.linalg

from coopnav.errors import EstimatorError
from coopnav.estimators.graph.core import PoseGraph
from coopnav.estimators.graph.factors import link_name
from coopnav.estimators.graph.linear import sparse_jacobian
from coopnav.estimators.parts import RobustKernel
from coopnav.frames import FloatArray
from coopnav.models.robust import MAD_TO_SIGMA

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
ODOMETRY_ROWS = ("along", "cross", "heading")  # BetweenFactorPose2's body-frame (x, y, theta)
RANGE_TYPES = (gtsam.RangeFactorPose2, gtsam.RangeFactor2D, gtsam.RangeFactorWithTransformBias2D, gtsam.CustomFactor)


@dataclass(frozen=True, slots=True)
class Components:
    """One variance-component step at one solution.

    Attributes:
        redundancy: Each row's ``r_i = 1 - H_ii``.
        squares: Each row's whitened squared residual ``b_i^2``.
        groups: Group name -> its rows' indices.
        sums: Group name -> ``(b^T b)_g`` (range groups: divided by ``kappa``).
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
    sums: Mapping[str, float]
    group_redundancy: Mapping[str, float]
    unknowns: int
    method: Method
    solve: Callable[[FloatArray], FloatArray]
    jacobian: Any
    residuals: FloatArray

    @property
    def factors(self) -> dict[str, float]:
        """Each group's own update ``f_g = (b^T b)_g / r_g`` (1 with no redundancy)."""
        return {g: self.sums[g] / r if r > 0 else 1.0 for g, r in self.group_redundancy.items()}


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


def jacobian(linear: gtsam.GaussianFactorGraph, values: gtsam.Values) -> tuple[Any, FloatArray, list[int]]:
    """The whitened ``A`` (sparse CSR), ``b`` and each factor's first row (rows follow factor order)."""
    dims = [linear.at(i).jacobian()[1].size for i in range(linear.size())]
    return sparse_jacobian(linear, values, dims)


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
        tree = linear.eliminateMultifrontal(gtsam.Ordering.OrderingType.METIS, gtsam.EliminateQR)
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


def names(core: PoseGraph) -> tuple[dict[int, tuple[str, int]], dict[int, str]]:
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
    poses, statics = names(core)
    rows: dict[str, list[int]] = {}
    for i in range(graph.size()):
        f = graph.at(i)
        keys = list(f.keys())
        if isinstance(f, gtsam.BetweenFactorPose2):
            vehicle = poses[keys[0]][0]
            for j, kind in enumerate(ODOMETRY_ROWS):
                rows.setdefault(f"odometry.{vehicle}.{kind}", []).append(starts[i] + j)
        elif isinstance(f, RANGE_TYPES):
            ends = [poses[k][0] if k in poses else statics[k] for k in keys[:2]]
            rows.setdefault(f"range.{link_name(*ends)}", []).append(starts[i])
    return {g: np.asarray(r, dtype=int) for g, r in rows.items()}


#: The robust range scale keeps rows within this many of its sigmas (a spurious range is far beyond).
_CLIP_SIGMAS = 3.0
#: A standard normal's variance inside +-c: ``1 - 2 c phi(c) / (2 Phi(c) - 1)``.
_CLIPPED_VARIANCE = 1.0 - 2.0 * _CLIP_SIGMAS * math.exp(-(_CLIP_SIGMAS**2) / 2.0) / math.sqrt(2.0 * math.pi) / math.erf(
    _CLIP_SIGMAS / math.sqrt(2.0)
)
#: Re-estimates from the clipped rows: each moves a MAD start most of the way to the inliers' scale.
_CLIP_PASSES = 5


def _raw_range_residuals(
    graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, starts: Sequence[int], rows: int
) -> FloatArray:
    """Each range row's error whitened by its Gaussian sigma alone, without the kernel's weight."""
    out = np.zeros(rows)
    for i in range(graph.size()):
        f = graph.at(i)
        if isinstance(f, RANGE_TYPES):
            model = f.noiseModel()
            base = model.noise() if isinstance(model, gtsam.noiseModel.Robust) else model
            out[starts[i]] = float(np.asarray(base.whiten(np.asarray(f.unwhitenedError(values))))[0])
    return out


def _mad_factor(residuals: FloatArray, redundancy: FloatArray) -> float:
    """A range group's variance factor from its standardised residuals, robustly (a clipped MAD start).

    A row's residual has variance ``f r_i`` under the model, so ``v_i / sqrt(r_i)`` has
    ``f``; its MAD ignores the spurious ranges a robust kernel is there for, which the
    weighted square sum counts (20 % spurious ranges of up to 100 m drove it from 0.9 to
    18 m of range sigma and the graph to an indeterminate system).
    """
    usable = redundancy > 1e-6  # a row the fit reproduces exactly says nothing about its noise
    if not np.any(usable):
        return 1.0
    x = residuals[usable] / np.sqrt(redundancy[usable])
    scale = MAD_TO_SIGMA * float(np.median(np.abs(x)))
    # The MAD alone still counts the spurious fifth as the upper tail (0.5 m read as 0.8 m):
    # re-estimate from the rows inside the clip, corrected for the truncated tails.
    for _ in range(_CLIP_PASSES):
        inside = np.abs(x) < _CLIP_SIGMAS * scale
        if not np.any(inside) or scale <= 0.0:
            break
        scale = math.sqrt(float(np.mean(x[inside] ** 2)) / _CLIPPED_VARIANCE)
    return scale * scale


def variance_components(core: PoseGraph, values: gtsam.Values, kappa: float = 1.0, seed: int = 0) -> Components:
    """One Förstner step at a solution: each group's redundancy and weighted square sum.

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
    a, b, starts = jacobian(linear, values)
    groups = row_groups(core, graph, starts)
    if not groups:
        raise EstimatorError("calibration: the graph has no odometry or range factor; add ranges first")
    h, method, solve = hat_diagonal(linear, a, groups, seed)
    redundancy, squares = 1.0 - h, b * b
    sums = {g: float(squares[rows].sum()) / (kappa if g.startswith("range.") else 1.0) for g, rows in groups.items()}
    group_r = {g: float(redundancy[rows].sum()) for g, rows in groups.items()}
    if core.config.robust.kind != "none":
        raw = _raw_range_residuals(graph, values, starts, b.size)
        for g, rows in groups.items():
            if g.startswith("range."):
                sums[g] = _mad_factor(raw[rows], redundancy[rows]) * group_r[g]
    return Components(redundancy, squares, groups, sums, group_r, a.shape[1], method, solve, a, b)

"""Range scale and bias unknowns solved with built-in factors: joint Gauss-Newton, poses eliminated.

A range with a scale unknown ``s`` (common or per link), or a bias ``b`` between two
vehicles, has no built-in GTSAM factor, and its Python ``CustomFactor`` costs about
0.26 ms a linearisation, most of it in the Python-C++ crossing. On Plaza1 (3529
ranges) the batch graph with a common scale took 111 s to build and 173 s in all,
against 2.6 s with a per-beacon bias (built-in factors).

The route, chosen by measurement on Plaza1 and Plaza2:

* **Fold.** At fixed ``theta`` (every ``s`` and ``b``) the factor's whitened error
  ``((1 + s) r + b - z) / sigma`` is exactly that of a built-in range factor of
  measured ``(z - b) / (1 + s)`` and sigma ``sigma / (1 + s)``, robust kernel
  included (:meth:`Profile.folded`): its linearisation is C++.
* **Step** every variable by the joint Gauss-Newton step (:meth:`Profile.step`): the
  ``x`` columns come from GTSAM's linearisation of the folded graph, the ``theta``
  columns (``sqrt(w) r / sigma`` for a scale, ``sqrt(w) / sigma`` for a bias, ``w``
  the kernel's weight) from numpy, and ``x`` is eliminated by one sparse LU of
  ``N_xx``; ``theta``'s step solves the Schur complement ``S = N_tt - N_tx N_xx^-1 N_xt``.
  The step equals the ``CustomFactor`` graph's own Gauss-Newton step (to 1e-13 in
  the tests). Plaza1: eight steps of about 0.2 s from the last checkpoint.
* Not alternation (a closed-form weighted least-squares ``theta`` with the poses
  held, then a pose solve): it ignores how the poses follow ``theta``, so it
  shrinks the scale's error only by ``1 - S / N_tt`` an iteration (0.46 on Plaza1,
  0.40 on Plaza2: nine iterations to a thousandth), each with a full pose solve.
* While the graph is built, a checkpoint solves the poses at the current ``theta``
  with GTSAM's default Levenberg-Marquardt, then takes one step.

Stopping rule: the whole step's length in its own standard errors, ``sqrt(d' N d)``,
is at most :data:`STEP_SIGMAS`: no variable would move by more than that fraction of
its standard error. A step that would raise the cost keeps its ``theta`` and polishes
the poses there instead (:func:`~coopnav.estimators.graph.polish.polish`). The
covariance and the calibration linearise the joint graph (with its ``CustomFactor``)
once, at the minimum, so both see the poses and the unknowns jointly.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gtsam
import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from coopnav.estimators.graph.factors import range_noise
from coopnav.estimators.graph.linear import key_columns, positions, sparse_jacobian, vector_values
from coopnav.estimators.graph.polish import ROUNDING as _ROUNDING
from coopnav.estimators.graph.polish import polish
from coopnav.estimators.parts import RobustKernel
from coopnav.frames import FloatArray

_LOG = logging.getLogger(__name__)
#: The final solve stops when its step is this many of its own standard errors: a
#: thousandth, far inside any answer's uncertainty (Plaza1's pose sigmas: 0.2 mm).
STEP_SIGMAS = 1e-3
#: The final solve takes at most this many steps (eight reach the stopping rule on Plaza1).
MAX_STEPS = 30
#: A scale step never takes ``1 + s`` below this: ranges half the true one are no working
#: modem's (``scale_sigma`` is at most 0.5 for the same reason).
MIN_SCALE_FACTOR = 0.5


def kernel_weights(robust: RobustKernel, u: FloatArray) -> FloatArray:
    """The kernel's IRLS weight ``w(u)`` of whitened errors (GTSAM's ``mEstimator.weight``)."""
    a, k = np.abs(np.asarray(u, dtype=np.float64)), robust.k
    if robust.kind == "huber":
        return np.where(a <= k, 1.0, k / np.maximum(a, k))
    if robust.kind == "cauchy":
        return np.asarray(1.0 / (1.0 + (a / k) ** 2))
    if robust.kind == "tukey":
        return np.where(a <= k, (1.0 - (np.minimum(a, k) / k) ** 2) ** 2, 0.0)
    return np.ones_like(a)


@dataclass(frozen=True, slots=True)
class UnknownRange:
    """A range whose factor has a bias or scale unknown no built-in factor takes.

    Attributes:
        index: Its factor's position in the graph.
        keys: The ranging vehicle's pose and the other end (a pose, or a beacon's point).
        b_is_pose: Whether the other end is a vehicle.
        measured_m: The horizontal range ``z``.
        sigma_m: Its one-sigma.
        robust: The kernel on its whitened error.
        bias: The link bias's key, if estimated.
        scale: The scale's key (common or the link's), if estimated.
    """

    index: int
    keys: tuple[int, int]
    b_is_pose: bool
    measured_m: float
    sigma_m: float
    robust: RobustKernel
    bias: int | None
    scale: int | None

    def folded(self, theta: Mapping[int, float], noises: dict[tuple[float, str, float], Any]) -> Any:
        """The built-in factor of the same whitened error at fixed unknowns (module docstring).

        Args:
            theta: The unknowns' values.
            noises: Noise models already made, by sigma and kernel (shared: GTSAM copies none).
        """
        factor = 1.0 + (theta[self.scale] if self.scale is not None else 0.0)
        bias = theta[self.bias] if self.bias is not None else 0.0
        sigma = self.sigma_m / factor
        key = (sigma, self.robust.kind, self.robust.k)  # plain values: hashing the dataclass costs
        noise = noises.get(key)
        if noise is None:
            noise = noises[key] = range_noise(sigma, self.robust)
        built_in = gtsam.RangeFactorPose2 if self.b_is_pose else gtsam.RangeFactor2D
        return built_in(*self.keys, (self.measured_m - bias) / factor, noise)


@dataclass(frozen=True, slots=True)
class _Arrays:
    """The unknown ranges' constants: ends' keys, ``z``, sigma, their unknowns' columns (-1: none), kernels."""

    ends: Any
    z: FloatArray
    sigma: FloatArray
    scale: Any
    bias: Any
    kernels: list[tuple[RobustKernel, Any]]


class Profile:
    """The unknown ranges of a batch graph and the profile solve over them (module docstring)."""

    def __init__(self, ranges: Sequence[UnknownRange] = ()) -> None:
        """Hold some unknown ranges (their ``index`` into the graph they belong to)."""
        self.ranges: list[UnknownRange] = list(ranges)
        self._parts: tuple[int, Any, Any, list[int]] | None = None  # (graph size, fixed, priors, rows)
        self._cached: tuple[int, _Arrays] | None = None

    def extend(self, ranges: Sequence[UnknownRange], offset: int) -> None:
        """Add the unknown ranges of factors appended to the graph at ``offset``."""
        self.ranges += [_shifted(u, offset) for u in ranges]

    @property
    def keys(self) -> list[int]:
        """The unknowns' keys, sorted (the step's columns)."""
        return sorted({k for u in self.ranges for k in (u.bias, u.scale) if k is not None})

    def split(self, graph: gtsam.NonlinearFactorGraph) -> tuple[Any, Any, list[int]]:
        """The factors but the unknown ranges, those on the unknowns alone, and the folded graph's rows.

        Those on the unknowns alone are their priors. Cached while the graph does not grow (a
        solve folds it at every step).
        """
        if self._parts is not None and self._parts[0] == graph.size():
            return self._parts[1], self._parts[2], self._parts[3]
        unknown = {u.index for u in self.ranges}
        keys = set(self.keys)
        fixed, priors = gtsam.NonlinearFactorGraph(), gtsam.NonlinearFactorGraph()
        for i in range(graph.size()):
            if i in unknown:
                continue
            factor = graph.at(i)
            (priors if set(factor.keys()) <= keys else fixed).add(factor)
        # The folded graph's rows: the fixed factors', then one per unknown range.
        rows = [int(fixed.at(i).dim()) for i in range(fixed.size())] + [1] * len(self.ranges)
        self._parts = (graph.size(), fixed, priors, rows)
        return fixed, priors, rows

    def folded(self, graph: gtsam.NonlinearFactorGraph, theta: Mapping[int, float]) -> tuple[Any, Any]:
        """The graph over the poses at fixed unknowns, and the factors on the unknowns alone.

        Args:
            graph: The joint graph.
            theta: The unknowns' values.

        Returns:
            ``(folded, priors)``: ``folded`` holds every factor of :meth:`split` and then each
            unknown range folded, in :attr:`ranges` order.
        """
        fixed, priors, _ = self.split(graph)
        folded = gtsam.NonlinearFactorGraph()
        folded.push_back(fixed)
        noises: dict[tuple[float, str, float], Any] = {}
        for u in self.ranges:
            folded.add(u.folded(theta, noises))
        return folded, priors

    def minimum(self, graph: gtsam.NonlinearFactorGraph, start: gtsam.Values, *, loose: bool = False) -> gtsam.Values:
        """The joint graph's minimum from a nearby start (``loose``: a checkpoint's one step).

        Joint Gauss-Newton steps (:meth:`step`) until the stopping rule (module docstring).
        A step that would raise the cost keeps its unknowns, and the poses are polished at
        them instead (:func:`~coopnav.estimators.graph.polish.polish` on the folded graph).

        Args:
            graph: The joint graph (its unknown ranges at :attr:`ranges`' indices).
            start: Every variable's starting value.
            loose: A checkpoint while the graph is built: the poses solved at the start's
                unknowns with GTSAM's default tolerances, then one step.

        Returns:
            Every variable's value.
        """
        theta = {k: start.atDouble(k) for k in self.keys}
        x = gtsam.Values(start)
        for k in theta:
            x.erase(k)
        folded, priors = self.folded(graph, theta)
        if loose:
            x = gtsam.LevenbergMarquardtOptimizer(folded, x).optimize()
        columns = key_columns(x)
        length = math.inf
        for _ in range(1 if loose else MAX_STEPS):
            d_theta, d_x, length = self.step(folded, priors, x, theta, columns)
            if not loose and length <= STEP_SIGMAS:
                break
            cost = _cost(folded, priors, x, theta)
            theta = self._moved(theta, d_theta)
            folded, priors = self.folded(graph, theta)
            stepped = x.retract(d_x)
            if not loose and _cost(folded, priors, stepped, theta) > cost * (1.0 + _ROUNDING):
                stepped = polish(folded, x)
            x = stepped
        else:
            if not loose:
                _LOG.warning("range unknowns: no convergence in %d steps (the last %.3g standard errors)",
                             MAX_STEPS, length)  # fmt: skip
        out = gtsam.Values(x)
        for k, v in theta.items():
            out.insert(k, v)
        return out

    def _arrays(self, theta_keys: list[int]) -> _Arrays:
        """The unknown ranges' constants as arrays (made once per set of ranges)."""
        if self._cached is None or self._cached[0] != len(self.ranges):
            col = {k: j for j, k in enumerate(theta_keys)}
            ranges = self.ranges
            kernels = [u.robust for u in ranges]
            self._cached = (len(ranges), _Arrays(
                ends=np.array([u.keys for u in ranges], dtype=np.uint64).reshape(-1, 2),
                z=np.array([u.measured_m for u in ranges]),
                sigma=np.array([u.sigma_m for u in ranges]),
                scale=np.array([col[u.scale] if u.scale is not None else -1 for u in ranges], dtype=int),
                bias=np.array([col[u.bias] if u.bias is not None else -1 for u in ranges], dtype=int),
                kernels=[(k, np.array([x == k for x in kernels])) for k in set(kernels)],
            ))  # fmt: skip
        return self._cached[1]

    def _moved(self, theta: Mapping[int, float], d_theta: FloatArray) -> dict[int, float]:
        scales = {u.scale for u in self.ranges if u.scale is not None}
        step = d_theta
        while True:
            moved = {k: theta[k] + float(d) for k, d in zip(theta, step, strict=True)}
            if all(1.0 + moved[k] >= MIN_SCALE_FACTOR for k in scales):
                return moved
            step = step / 2.0

    def step(
        self, folded: Any, priors: Any, x: gtsam.Values, theta: Mapping[int, float],
        columns: Sequence[tuple[int, int, int]] | None = None,
    ) -> tuple[FloatArray, gtsam.VectorValues, float]:  # fmt: skip
        """The joint Gauss-Newton step, solved with the poses eliminated (module docstring).

        Args:
            folded: The folded graph (:meth:`folded`: the unknown ranges last, in order).
            priors: The factors on the unknowns alone.
            x: The poses' (and beacons') values.
            theta: The unknowns' values, in :attr:`keys` order.
            columns: ``x``'s columns (:func:`~coopnav.estimators.graph.linear.key_columns`; made here if not given).

        Returns:
            ``(d_theta, d_x, length)``: the unknowns' step (in ``theta``'s order), the
            poses' step, and the whole step's length in its standard errors,
            ``sqrt(d' N d)`` (``N d = g`` at the step ``d``: ``sqrt(d' g)``).
        """
        rows = self._parts[3] if self._parts is not None else [int(folded.at(i).dim()) for i in range(folded.size())]
        a_x, b, starts = sparse_jacobian(folded.linearize(x), x, rows)
        arrays = self._arrays(list(theta))
        keys, xy = positions(x)
        diff = xy[np.searchsorted(keys, arrays.ends[:, 0])] - xy[np.searchsorted(keys, arrays.ends[:, 1])]
        r = np.hypot(diff[:, 0], diff[:, 1])
        values = np.append(np.fromiter(theta.values(), dtype=np.float64, count=len(theta)), 0.0)  # [-1]: none
        s, bias, sigma = values[arrays.scale], values[arrays.bias], arrays.sigma
        e = ((1.0 + s) * r + bias - arrays.z) / sigma
        w = np.ones_like(e)
        for kernel, mask in arrays.kernels:
            w[mask] = np.sqrt(kernel_weights(kernel, e[mask]))
        row = np.asarray(starts[len(starts) - 1 - r.size : -1])  # the unknown ranges come last
        scaled, biased = arrays.scale >= 0, arrays.bias >= 0
        t_rows = np.concatenate([row[scaled], row[biased]])
        t_cols = np.concatenate([arrays.scale[scaled], arrays.bias[biased]])
        t_vals = np.concatenate([(w * r / sigma)[scaled], (w / sigma)[biased]])
        a_t = scipy.sparse.csr_matrix((t_vals, (t_rows, t_cols)), shape=(a_x.shape[0], len(theta)))
        n_xx = (a_x.T @ a_x).tocsc()
        n_xt = np.asarray((a_x.T @ a_t).todense())
        n_tt = np.asarray((a_t.T @ a_t).todense())
        g_x, g_t = np.asarray(a_x.T @ b), np.asarray(a_t.T @ b)
        if priors.size():
            p_values = _theta_values(theta)
            order = gtsam.Ordering()
            for k in theta:
                order.push_back(k)
            a_p, b_p = priors.linearize(p_values).jacobian(order)
            n_tt += a_p.T @ a_p
            g_t += a_p.T @ b_p
        # COLAMD: 5x less time than MMD here; N_xx is symmetric positive definite, so no pivoting.
        lu = scipy.sparse.linalg.splu(n_xx, permc_spec="COLAMD", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})  # fmt: skip
        solved = lu.solve(np.column_stack([g_x, n_xt]))
        y, xt = solved[:, 0], solved[:, 1:]
        schur = n_tt - n_xt.T @ xt
        d_theta = np.linalg.solve(schur, g_t - n_xt.T @ y)
        d_x = y - xt @ d_theta
        length = math.sqrt(max(float(d_x @ g_x + d_theta @ g_t), 0.0))
        return d_theta, vector_values(key_columns(x) if columns is None else columns, d_x), length


def _cost(folded: Any, priors: Any, x: gtsam.Values, theta: Mapping[int, float]) -> float:
    """The joint graph's cost: the folded factors at ``x`` and the unknowns' own factors."""
    return float(folded.error(x)) + float(priors.error(_theta_values(theta)))


def _theta_values(theta: Mapping[int, float]) -> gtsam.Values:
    out = gtsam.Values()
    for k, v in theta.items():
        out.insert(k, v)
    return out


def minimum(graph: gtsam.NonlinearFactorGraph, ranges: Sequence[UnknownRange], start: gtsam.Values) -> gtsam.Values:
    """A graph's minimum from a nearby start: :func:`polish`, or the profile solve if it has unknown ranges."""
    return Profile(ranges).minimum(graph, start) if ranges else polish(graph, start)


def _shifted(u: UnknownRange, offset: int) -> UnknownRange:
    return UnknownRange(u.index + offset, u.keys, u.b_is_pose, u.measured_m, u.sigma_m, u.robust, u.bias, u.scale)

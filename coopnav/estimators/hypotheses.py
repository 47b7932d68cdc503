"""Global initialisation: every rigid placement of the LV's DR track that the ranges allow.

Before the ranges, the LV's DR track is known only up to an unknown rigid
motion relative to the FV's: its origin may be tens of metres off (a dive
start) and its heading off by the compass biases. Over a window where drift
is small, the truly relative LV position at the ``k``-th range is

    L_k = o + u + R(phi) (l_k - o),

with ``l_k`` the LV's DR position, ``o`` its DR origin, ``u`` the unknown
shift and ``phi`` the unknown rotation; the range is ``|L_k - f_k|`` with
``f_k`` the FV's DR position (the FV's frame is the gauge). The cost in
``(u, phi)`` is not convex: a straight run has a mirror image, few ranges
have a ring. So the search is global:

1. a grid over ``phi`` (the prior's span, a whole turn if it is that loose);
2. for each ``phi`` the shift in closed form: ``r_k^2 = |u - g_k|^2`` with
   ``g_k = f_k - o - R(phi)(l_k - o)``, minus its mean, is linear in ``u``
   (the thesis's multi-point triangulation), reweighted for outliers;
3. the mirror image of each shift across the principal line of the ``g_k``;
4. every candidate refined at once (one Levenberg-Marquardt per start, the
   starts stacked in arrays) on the robust (Cauchy) cost with the prior; a
   start that reaches the basin of a cheaper one stops early, and the
   distinct minima are ranked by cost.

The result says when the data cannot decide: a runner-up whose posterior
probability (from the cost difference, scaled by the variance factor the
best fit shows) exceeds ``InitConfig.ambiguity_probability`` makes the
initialisation ambiguous. The window and placement records, and the statistics
that judge a state against a window, are :mod:`coopnav.estimators.placement`'s.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import TypeVar

import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.parts import InitConfig
from coopnav.estimators.placement import (
    SAME_MINIMUM,
    Hypothesis,
    Initialisation,
    RangeWindow,
    mad_factor,
    posterior_weights,
)
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior
from coopnav.models.robust import CAUCHY_K, MAD_TO_SIGMA, cauchy

#: Levenberg-Marquardt steps per candidate: the cost is three-dimensional and each start is near its minimum.
_GN_STEPS = 30
#: Reweighting passes of the closed-form shift (each halves an outlier's pull, at least).
_IRLS_PASSES = 4
#: A step lowering the cost by less than this fraction (of the cost, at least 1) has converged
#: (costs are chi-square sized); public so that tests bound the minimum from the same number.
COST_TOL = 1e-10
#: Damping beyond which no step lowers the cost: the start is at a minimum.
_MAX_DAMPING = 1e8
#: The refinement steps after which starts that reached a cheaper one's basin stop (early merge).
_MERGE_AT = frozenset({0, 1, 2, 4, 8, 16})

_T = TypeVar("_T")
#: A computation that pauses (yields ``None``) between pieces of work and returns a ``_T``.
Steps = Generator[None, None, _T]


def run_steps(steps: Steps[_T]) -> _T:
    """Run a stepped computation (:data:`Steps`) to its end; its result."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value  # type: ignore[no-any-return]


def _prior_sigmas(prior: DriftPrior) -> FloatArray:
    """The prior's one-sigmas of ``(u_n, u_e, phi)``: zero shift and zero rotation expected."""
    return np.array([prior.offset_sigma_m, prior.offset_sigma_m, prior.heading_offset_sigma])


def _residuals(window: RangeWindow, p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Whitened range residuals ``(m, n)`` and their Jacobian ``(m, n, 3)`` at ``m`` points ``p = (u_n, u_e, phi)``."""
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
    d = window.lv - window.origin
    dn, de = d[:, 0][None, :], d[:, 1][None, :]
    rel_n = window.origin[0] + p[:, 0][:, None] + dn * c - de * s - window.fv[:, 0]
    rel_e = window.origin[1] + p[:, 1][:, None] + dn * s + de * c - window.fv[:, 1]
    rho = np.maximum(np.hypot(rel_n, rel_e), 1e-9)
    un, ue = rel_n / rho, rel_e / rho
    # d rel / d phi: the displacement turned by phi + 90 deg.
    along = un * (-dn * s - de * c) + ue * (dn * c - de * s)
    sig = window.sigma_m[None, :]
    jac = -np.stack([un, ue, along], axis=-1) / sig[..., None]
    return (window.range_m - rho) / sig, jac


def _costs(window: RangeWindow, p: FloatArray, sig: FloatArray, k: float) -> FloatArray:
    """The robust cost with the prior at each of ``m`` points ``(m, 3)``."""
    c, s = np.cos(p[:, 2])[:, None], np.sin(p[:, 2])[:, None]
    d = window.lv - window.origin
    rel_n = (window.origin[0] - window.fv[:, 0]) + p[:, 0][:, None] + d[:, 0] * c - d[:, 1] * s
    rel_e = (window.origin[1] - window.fv[:, 1]) + p[:, 1][:, None] + d[:, 0] * s + d[:, 1] * c
    x = (window.range_m - np.maximum(np.hypot(rel_n, rel_e), 1e-9)) / window.sigma_m
    return np.asarray(cauchy(x, k)[0].sum(axis=1) + ((p / sig) ** 2).sum(axis=1))


def _information(window: RangeWindow, p: FloatArray, sig: FloatArray, k: float) -> tuple[FloatArray, FloatArray]:
    """The Cauchy-weighted information ``(m, 3, 3)`` and the gradient step's right side ``(m, 3)``."""
    x, jac = _residuals(window, p)
    _, w = cauchy(x, k)
    wj = jac * w[..., None]
    info = np.einsum("mni,mnj->mij", wj, jac) + np.diag(1.0 / sig**2)
    grad = np.einsum("mni,mn->mi", wj, x) + p / sig**2
    return info, grad


def _refine(
    window: RangeWindow, starts: FloatArray, prior: DriftPrior, k: float
) -> Steps[tuple[FloatArray, FloatArray, FloatArray]]:
    """Levenberg-Marquardt with Cauchy reweighting from every start at once: minima, costs, information.

    Damped, with a step kept only if it lowers the cost: undamped Gauss-Newton on a
    window of a few ranges overshoots along the poorly determined direction. Each
    start runs its own damping and stops on its own; they only share the arrays.
    Stepped: it pauses after each piece of work over all the starts (the information, each
    damping trial, the early merge's information), each bounded by the starts times the ranges.
    """
    sig = _prior_sigmas(prior)
    p = starts.copy()
    cost = _costs(window, p, sig, k)
    lam = np.full(len(p), 1e-3)
    active = np.ones(len(p), dtype=bool)
    alive = np.all(np.isfinite(p), axis=1)
    active &= alive
    for step_no in range(_GN_STEPS):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        info, grad = _information(window, p[idx], sig, k)
        yield
        # The quadratic model's best decrease g^T H^-1 g: once below the tolerance no step can
        # lower the cost by more, and the damping need not climb to its limit to find that out.
        predicted = np.einsum("mi,mi->m", grad, np.linalg.solve(info, grad[..., None])[..., 0])
        flat = ~(predicted > COST_TOL * np.maximum(cost[idx], 1.0))
        active[idx[flat]] = False
        idx, info, grad = idx[~flat], info[~flat], grad[~flat]
        if not idx.size:
            break
        base, base_cost, lam_i = p[idx], cost[idx], lam[idx]
        trial, trial_cost = base.copy(), np.full(idx.size, np.inf)
        pending = np.ones(idx.size, dtype=bool)
        while True:
            todo = np.flatnonzero(pending & (lam_i < _MAX_DAMPING))
            if not todo.size:
                break
            a = info[todo] + lam_i[todo, None, None] * (
                np.eye(3) * np.diagonal(info[todo], axis1=1, axis2=2)[:, None, :]
            )
            step = -np.linalg.solve(a, grad[todo][..., None])[..., 0]
            t = base[todo] + step
            t[:, 2] -= math.tau * np.round(t[:, 2] / math.tau)
            tc = _costs(window, t, sig, k)
            ok = tc <= base_cost[todo]
            trial[todo[ok]], trial_cost[todo[ok]] = t[ok], tc[ok]
            pending[todo[ok]] = False
            lam_i[todo[~ok]] *= 10.0
            yield
        moved = ~pending  # the others found no step lowering the cost: at a minimum
        converged = base_cost - trial_cost <= COST_TOL * np.maximum(base_cost, 1.0)
        p[idx[moved]], cost[idx[moved]] = trial[moved], trial_cost[moved]
        lam[idx[moved]] = np.maximum(lam_i[moved] / 10.0, 1e-9)
        active[idx[pending | (moved & converged)]] = False
        if step_no in _MERGE_AT:
            yield from _merge_early(window, p, cost, active, alive, sig, k)
    info, _ = _information(window, p, sig, k)
    return p[alive], cost[alive], info[alive]


def _merge_early(
    window: RangeWindow, p: FloatArray, cost: FloatArray, active: FloatArray, alive: FloatArray, sig: FloatArray,
    k: float,
) -> Steps[None]:  # fmt: skip
    """Stop every start that has come within one minimum's reach of a cheaper one (``alive``/``active`` in place).

    Two starts closer than :data:`SAME_MINIMUM` are in one basin: the final merge
    would keep the cheaper, so the dearer one need not be refined further.
    """
    idx = np.flatnonzero(alive)
    if idx.size < 2 or not active[idx].any():
        return
    covs = np.linalg.inv(_information(window, p[idx], sig, k)[0])
    order = idx[np.argsort(cost[idx], kind="stable")]
    pos = {int(j): i for i, j in enumerate(idx)}
    kept: list[int] = []
    yield  # their information
    for j in order:
        if kept and active[j]:
            diff = p[j] - p[kept]
            diff[:, 2] -= math.tau * np.round(diff[:, 2] / math.tau)
            both = covs[pos[int(j)]] + covs[[pos[i] for i in kept]]
            dist = np.einsum("mi,mi->m", diff, np.linalg.solve(both, diff[..., None])[..., 0])
            if np.any(dist < SAME_MINIMUM):
                alive[j] = active[j] = False
                continue
        kept.append(int(j))


def _closed_form_starts(window: RangeWindow, phis: FloatArray, k: float) -> FloatArray:
    """For every rotation the shift from the squared ranges and its two mirror images: ``(3 len(phis), 3)``.

    All rotations at once; the least squares is the minimum-norm one (a straight run's
    rank-one system gives the foot on its line).
    """
    c, s = np.cos(phis)[:, None], np.sin(phis)[:, None]
    d = window.lv - window.origin
    g = np.stack([window.fv[:, 0] - window.origin[0] - (d[:, 0] * c - d[:, 1] * s),
                  window.fv[:, 1] - window.origin[1] - (d[:, 0] * s + d[:, 1] * c)], axis=-1)  # fmt: skip
    r2 = window.range_m**2
    inv_var = 1.0 / window.sigma_m**2
    w = np.broadcast_to(inv_var, phis.shape + inv_var.shape).copy()
    gg = np.sum(g * g, axis=-1)
    u = np.zeros((len(phis), 2))
    floor = float(np.min(window.sigma_m))
    for _ in range(_IRLS_PASSES):
        ws = w.sum(axis=1, keepdims=True)
        gm = np.einsum("pn,pni->pi", w, g) / ws
        a = -2.0 * (g - gm[:, None, :])
        b = r2 - np.sum(w * r2, axis=1, keepdims=True) / ws - (gg - np.sum(w * gg, axis=1, keepdims=True) / ws)
        sw = np.sqrt(w)
        u = np.einsum("pin,pn->pi", np.linalg.pinv(a * sw[..., None]), b * sw)
        res = window.range_m - np.hypot(u[:, None, 0] - g[..., 0], u[:, None, 1] - g[..., 1])
        scale = np.maximum(MAD_TO_SIGMA * np.median(np.abs(res), axis=1), floor)
        w = cauchy(res / scale[:, None], k)[1] * inv_var
    # The principal line of the g_k: along a straight relative run the shift is only known up to
    # its mirror image across it (and the linear solve gave the foot on the line, or one side).
    ws = w.sum(axis=1, keepdims=True)
    gm = np.einsum("pn,pni->pi", w, g) / ws
    dg = g - gm[:, None, :]
    cov = np.einsum("pn,pni,pnj->pij", w, dg, dg) / ws[..., None]
    axis = np.linalg.eigh(cov)[1][..., -1]
    along = gm + axis * np.einsum("pi,pi->p", u - gm, axis)[:, None]
    normal = np.stack([-axis[:, 1], axis[:, 0]], axis=-1)
    side = np.einsum("pi,pi->p", u - gm, normal)
    off_line = np.sqrt(np.maximum(r2 - np.sum((along[:, None, :] - g) ** 2, axis=-1), 0.0))
    height = np.maximum(np.abs(side), np.sum(w * off_line, axis=1) / ws[:, 0])
    shifts = np.stack([u, along + normal * height[:, None], along - normal * height[:, None]], axis=1)
    return np.concatenate([shifts, np.repeat(phis[:, None, None], 3, axis=1)], axis=-1).reshape(-1, 3)


def _headings(prior: DriftPrior, step: float) -> FloatArray:
    """The rotation grid: the prior's 3-sigma span, a whole turn when that is wider."""
    span = min(math.pi, 3.0 * prior.heading_offset_sigma)
    n = max(1, math.ceil(2.0 * span / step))
    if span >= math.pi:
        return np.asarray(np.arange(n) * (math.tau / n) - math.pi, dtype=np.float64)
    return np.linspace(-span, span, n + 1)


def initialise(window: RangeWindow, prior: DriftPrior, config: InitConfig, k: float = CAUCHY_K) -> Initialisation:
    """Every distinct rigid placement of the LV's DR the window's ranges allow (module docstring).

    :func:`initialise_steps` run whole; its arguments, result and errors.
    """
    return run_steps(initialise_steps(window, prior, config, k))


def initialise_steps(
    window: RangeWindow, prior: DriftPrior, config: InitConfig, k: float = CAUCHY_K
) -> Steps[Initialisation]:
    """:func:`initialise` in pieces: it pauses after the closed-form starts and after each refinement step.

    An onboard graph spreads a re-check over several updates this way; the result is the same.

    Args:
        window: The ranges.
        prior: The unknown offset's prior (``offset_sigma_m``, ``heading_offset_sigma``).
        config: Grid step and ambiguity threshold.
        k: The Cauchy width in sigmas.

    Returns:
        The initialisation.

    Raises:
        EstimatorError: For fewer than three ranges (three unknowns).
    """
    if len(window) < 3:
        raise EstimatorError(f"initialise: {len(window)} ranges cannot place a track (3 unknowns); wait for more")
    starts = np.vstack(
        [np.zeros(3), _closed_form_starts(window, _headings(prior, math.radians(config.heading_step_deg)), k)]
    )
    yield
    return (yield from _minima(window, starts, prior, k))


def refined(window: RangeWindow, prior: DriftPrior, found: Initialisation, k: float = CAUCHY_K) -> Initialisation:
    """The minima of ``window`` reached from an earlier search's placements (and no shift, no turn).

    No grid: a window grown by a range or two from the one ``found`` searched keeps its
    minima near the old ones, so refining those few costs a fraction of a search (the
    held start's estimate takes one a range: :mod:`coopnav.estimators.graph.held`).

    Args:
        window: The ranges (three or more), with the origin ``found`` placed about.
        prior: The placement's prior.
        found: The earlier search.
        k: The Cauchy width in sigmas.

    Returns:
        The initialisation.
    """
    if len(window) < 3:
        raise EstimatorError(f"refined: {len(window)} ranges cannot place a track (3 unknowns); wait for more")
    starts = np.array([np.zeros(3), *([h.shift[0], h.shift[1], h.rotation] for h in found.hypotheses)])
    return run_steps(_minima(window, starts, prior, k))


def _minima(window: RangeWindow, starts: FloatArray, prior: DriftPrior, k: float) -> Steps[Initialisation]:
    """The distinct minima reached from ``starts`` ``(m, 3)``, merged, weighted, scaled (as initialise_steps)."""
    # A closed-form shift already off the principal line is its own mirror image: refine each start once.
    _, first = np.unique(starts, axis=0, return_index=True)
    minima, costs, infos = yield from _refine(window, starts[np.sort(first)], prior, k)
    finite = np.all(np.isfinite(minima), axis=1) & np.all(np.isfinite(infos), axis=(1, 2))
    minima, costs, infos = minima[finite], costs[finite], infos[finite]
    covs = np.linalg.inv(infos)
    found: list[tuple[FloatArray, float, FloatArray]] = []
    kept: list[int] = []  # the index of each found minimum's current representative
    for j in range(len(minima)):
        if kept:
            diff = minima[j] - minima[kept]
            diff[:, 2] -= math.tau * np.round(diff[:, 2] / math.tau)
            dist = np.einsum("mi,mi->m", diff, np.linalg.solve(covs[j] + covs[kept], diff[..., None])[..., 0])
            same = np.flatnonzero(dist < SAME_MINIMUM)
            if same.size:
                i = int(same[0])
                if costs[j] < found[i][1]:
                    found[i], kept[i] = (minima[j], float(costs[j]), infos[j]), j
                continue
        found.append((minima[j], float(costs[j]), infos[j]))
        kept.append(j)
    found.sort(key=lambda f: f[1])
    best_x = _residuals(window, found[0][0][None, :])[0][0]
    n = len(window)
    # A fit worse than its noise (noise understated, or drift within the window) widens everything.
    # The scale is the residuals' MAD, not the kernel-weighted sum: Cauchy weights shrink a
    # tenfold-understated noise to a factor of about 5 instead of 100, and the MAD ignores outliers.
    factor = max(1.0, mad_factor(float(np.median(np.abs(best_x))), n))
    weights = posterior_weights(np.array([c for _, c, _ in found]), factor)
    hyps = tuple(
        Hypothesis(p[:2].copy(), float(p[2]), c, np.asarray(np.linalg.inv(info) * factor), window.origin.copy())
        for p, c, info in found
    )  # fmt: skip
    return Initialisation(hyps, weights, factor, len(window))

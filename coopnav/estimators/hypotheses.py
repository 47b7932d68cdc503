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
4. each candidate refined by Gauss-Newton on the robust (Cauchy) cost with
   the prior, and the distinct minima ranked by cost.

The result says when the data cannot decide: a runner-up whose posterior
probability (from the cost difference, scaled by the variance factor the
best fit shows) exceeds ``InitConfig.ambiguity_probability`` makes the
initialisation ambiguous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coopnav.errors import EstimatorError
from coopnav.estimators.parts import InitConfig
from coopnav.frames import FloatArray
from coopnav.models.drift import DriftPrior

#: Cauchy's 95 %-efficiency width (in sigmas), as the graphs' default kernel.
CAUCHY_K = 2.3849
#: Levenberg-Marquardt steps per candidate: the cost is three-dimensional and each start is near its minimum.
_GN_STEPS = 30
#: Reweighting passes of the closed-form shift (each halves an outlier's pull, at least).
_IRLS_PASSES = 4
#: A step lowering the cost by less than this fraction has converged (costs are chi-square sized).
_COST_TOL = 1e-10
#: Damping beyond which no step lowers the cost: the start is at a minimum.
_MAX_DAMPING = 1e8
#: Chi-square(3) at 0.99: two minima closer than this in Mahalanobis distance are one.
_SAME_MINIMUM = 11.34
#: MAD to sigma for a normal distribution.
_MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True, slots=True)
class RangeWindow:
    """The ranges one decision is made from, with both DR positions at their times.

    Attributes:
        fv: FV DR positions ``(n, 2)``.
        lv: LV DR positions ``(n, 2)``.
        origin: The LV's DR origin ``(2,)``: the pivot of the rotation.
        range_m: Horizontal ranges ``(n,)``.
        sigma_m: Their one-sigmas ``(n,)``.
    """

    fv: FloatArray
    lv: FloatArray
    origin: FloatArray
    range_m: FloatArray
    sigma_m: FloatArray

    def __post_init__(self) -> None:
        n = len(self.range_m)
        shapes = (self.fv.shape, self.lv.shape, self.origin.shape, self.sigma_m.shape)
        if shapes != ((n, 2), (n, 2), (2,), (n,)):
            raise EstimatorError(f"RangeWindow: inconsistent shapes {shapes} for {n} ranges")

    @staticmethod
    def of(
        fv: list[tuple[float, float]], lv: list[tuple[float, float]], origin: tuple[float, float],
        range_m: list[float], sigma_m: list[float],
    ) -> RangeWindow:  # fmt: skip
        """A window from plain lists."""
        return RangeWindow(
            np.asarray(fv, dtype=np.float64).reshape(-1, 2), np.asarray(lv, dtype=np.float64).reshape(-1, 2),
            np.asarray(origin, dtype=np.float64), np.asarray(range_m, dtype=np.float64),
            np.asarray(sigma_m, dtype=np.float64),
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self.range_m)


def _rot(phi: float) -> FloatArray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True, slots=True)
class Hypothesis:
    """One rigid placement of the LV's DR: ``L = o + shift + R(rotation)(l - o)``.

    Attributes:
        shift: ``u`` (north, east), m.
        rotation: ``phi``, rad.
        cost: Robust cost with the prior, in (variance-factor-free) chi-square units.
        covariance: 3x3 covariance of ``(u_n, u_e, phi)``, scaled by the variance factor.
        origin: The LV's DR origin the rotation is about.
    """

    shift: FloatArray
    rotation: float
    cost: float
    covariance: FloatArray
    origin: FloatArray

    def correction(self, lv: FloatArray) -> FloatArray:
        """The correction to the LV's DR position ``lv`` (m): ``L - l`` (``lv`` of shape ``(2,)`` or ``(n, 2)``)."""
        d = np.asarray(lv, dtype=np.float64) - self.origin
        return np.asarray(self.shift + d @ (_rot(self.rotation) - np.eye(2)).T)

    def correction_covariance(self, lv: FloatArray) -> FloatArray:
        """The 2x2 covariance of :meth:`correction` at ``lv``."""
        d = np.asarray(lv, dtype=np.float64) - self.origin
        turned = _rot(self.rotation) @ np.array([-d[1], d[0]])
        jac = np.column_stack([np.eye(2), turned])
        return np.asarray(jac @ self.covariance @ jac.T)


@dataclass(frozen=True, slots=True)
class Initialisation:
    """The distinct minima, best first, and what they say together.

    Attributes:
        hypotheses: The distinct minima by cost.
        weights: Their posterior probabilities (sum 1).
        variance_factor: The best fit's residual variance (robust: from the median absolute
            residual), corrected for the three fitted unknowns; at least 1.
        ranges: How many ranges decided it.
    """

    hypotheses: tuple[Hypothesis, ...]
    weights: tuple[float, ...]
    variance_factor: float
    ranges: int

    @property
    def best(self) -> Hypothesis:
        """The lowest-cost placement."""
        return self.hypotheses[0]

    def alternatives(self, probability: float) -> tuple[Hypothesis, ...]:
        """The placements other than the best whose probability exceeds ``probability``."""
        return tuple(h for h, w in zip(self.hypotheses[1:], self.weights[1:], strict=True) if w > probability)

    def spread(self, lv: FloatArray, probability: float) -> FloatArray:
        """The second moment about the best's correction at ``lv`` of every plausible placement (2x2).

        What an honest covariance for the best's correction is when others remain
        plausible: each one's own covariance plus its squared distance, weighted.
        """
        best_c = self.best.correction(lv)
        kept = [(h, w) for h, w in zip(self.hypotheses, self.weights, strict=True) if w > probability or h is self.best]
        total = sum(w for _, w in kept)
        out = np.zeros((2, 2))
        for h, w in kept:
            d = h.correction(lv) - best_c
            out += (w / total) * (h.correction_covariance(lv) + np.outer(d, d))
        return out


def range_cost(window: RangeWindow, corrections: FloatArray, k: float = CAUCHY_K) -> float:
    """The robust range cost (no prior) of given corrections to the window's LV positions.

    The same Cauchy cost :func:`initialise` minimises, so a state's cost on a window
    (an estimator's corrections there) compares with a hypothesis's
    (``hypothesis.correction(window.lv)``).

    Args:
        window: The ranges.
        corrections: The correction at each range, ``(n, 2)``.
        k: The Cauchy width in sigmas.

    Returns:
        The cost, in chi-square units.
    """
    rel = window.lv + np.asarray(corrections, dtype=np.float64) - window.fv
    x = (window.range_m - np.hypot(rel[:, 0], rel[:, 1])) / window.sigma_m
    return float(np.sum(_cauchy(x, k)[0]))


def _residuals(window: RangeWindow, p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Whitened range residuals and their Jacobian ``(n, 3)`` at ``p = (u_n, u_e, phi)``."""
    rot = _rot(float(p[2]))
    d = window.lv - window.origin
    rel = window.origin + p[:2] + d @ rot.T - window.fv
    rho = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
    unit = rel / rho[:, None]
    turned = np.stack([-d[:, 1], d[:, 0]], axis=-1) @ rot.T
    jac = np.column_stack([unit, np.einsum("ij,ij->i", unit, turned)])
    s = window.sigma_m
    return (window.range_m - rho) / s, -jac / s[:, None]


def _cauchy(x: FloatArray, k: float) -> tuple[FloatArray, FloatArray]:
    """Cauchy cost ``k^2 log(1 + (x/k)^2)`` per residual and its IRLS weight."""
    q = 1.0 + (x / k) ** 2
    return k * k * np.log(q), 1.0 / q


def _prior_terms(p: FloatArray, prior: DriftPrior) -> tuple[FloatArray, FloatArray]:
    """Whitened prior residuals and Jacobian: zero shift and zero rotation, with their sigmas."""
    sig = np.array([prior.offset_sigma_m, prior.offset_sigma_m, prior.heading_offset_sigma])
    return -p / sig, np.diag(1.0 / sig)


def _cost(window: RangeWindow, p: FloatArray, prior: DriftPrior, k: float) -> float:
    rot = _rot(float(p[2]))
    rel = window.origin + p[:2] + (window.lv - window.origin) @ rot.T - window.fv
    x = (window.range_m - np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)) / window.sigma_m
    px, _ = _prior_terms(p, prior)
    return float(np.sum(_cauchy(x, k)[0]) + px @ px)


def _refine(window: RangeWindow, p0: FloatArray, prior: DriftPrior, k: float) -> tuple[FloatArray, float, FloatArray]:
    """Levenberg-Marquardt with Cauchy reweighting from ``p0``; the minimum, its cost and its information.

    Damped, with a step kept only if it lowers the cost: undamped Gauss-Newton on a
    window of a few ranges overshoots along the poorly determined direction.
    """
    p = p0.copy()
    cost = _cost(window, p, prior, k)
    lam = 1e-3
    info = np.eye(3)
    for _ in range(_GN_STEPS):
        x, jac = _residuals(window, p)
        _, w = _cauchy(x, k)
        px, pj = _prior_terms(p, prior)
        info = (jac * w[:, None]).T @ jac + pj.T @ pj
        grad = (jac * w[:, None]).T @ x + pj.T @ px
        while lam < _MAX_DAMPING:
            step = -np.linalg.solve(info + lam * np.diag(np.diag(info)), grad)
            trial = p + step
            trial[2] = math.remainder(float(trial[2]), math.tau)
            trial_cost = _cost(window, trial, prior, k)
            if trial_cost <= cost:
                break
            lam *= 10.0
        else:
            break  # no step lowers the cost: a minimum
        converged = cost - trial_cost <= _COST_TOL * max(cost, 1.0)
        p, cost, lam = trial, trial_cost, max(lam / 10.0, 1e-9)
        if converged:
            break
    x, jac = _residuals(window, p)
    _, w = _cauchy(x, k)
    _, pj = _prior_terms(p, prior)
    info = (jac * w[:, None]).T @ jac + pj.T @ pj
    return p, cost, info


def _closed_form_shifts(window: RangeWindow, phi: float, k: float) -> list[FloatArray]:
    """The shift(s) for one rotation from the squared ranges, and their mirror images."""
    g = window.fv - window.origin - (window.lv - window.origin) @ _rot(phi).T
    r2 = window.range_m**2
    w = 1.0 / window.sigma_m**2
    u = np.zeros(2)
    for _ in range(_IRLS_PASSES):
        gm = (w[:, None] * g).sum(0) / w.sum()
        a = -2.0 * (g - gm)
        b = r2 - np.sum(w * r2) / w.sum() - (np.sum(g * g, 1) - np.sum(w * np.sum(g * g, 1)) / w.sum())
        sw = np.sqrt(w)
        u = np.linalg.lstsq(a * sw[:, None], b * sw, rcond=None)[0]
        res = window.range_m - np.hypot(*(u - g).T)
        scale = max(_MAD_TO_SIGMA * float(np.median(np.abs(res))), float(np.min(window.sigma_m)))
        w = _cauchy(res / scale, k)[1] / window.sigma_m**2
    # The principal line of the g_k: along a straight relative run the shift is only known up to
    # its mirror image across it (and the linear solve gave the foot on the line, or one side).
    gm = (w[:, None] * g).sum(0) / w.sum()
    cov = ((g - gm) * w[:, None]).T @ (g - gm) / w.sum()
    axis = np.linalg.eigh(cov)[1][:, -1]
    along = gm + axis * float((u - gm) @ axis)
    normal = np.array([-axis[1], axis[0]])
    side = float((u - gm) @ normal)
    off_line = np.sqrt(np.maximum(r2 - np.sum((along - g) ** 2, 1), 0.0))
    height = max(abs(side), float(np.sum(w * off_line) / w.sum()))
    return [u, along + normal * height, along - normal * height]


def _headings(prior: DriftPrior, step: float) -> FloatArray:
    """The rotation grid: the prior's 3-sigma span, a whole turn when that is wider."""
    span = min(math.pi, 3.0 * prior.heading_offset_sigma)
    n = max(1, math.ceil(2.0 * span / step))
    if span >= math.pi:
        return np.asarray(np.arange(n) * (math.tau / n) - math.pi, dtype=np.float64)
    return np.linspace(-span, span, n + 1)


def initialise(window: RangeWindow, prior: DriftPrior, config: InitConfig, k: float = CAUCHY_K) -> Initialisation:
    """Every distinct rigid placement of the LV's DR the window's ranges allow (module docstring).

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
    found: list[tuple[FloatArray, float, FloatArray]] = []
    starts = [np.zeros(3)]
    for phi in _headings(prior, math.radians(config.heading_step_deg)):
        starts += [np.array([u[0], u[1], phi]) for u in _closed_form_shifts(window, float(phi), k)]
    for p0 in starts:
        p, cost, info = _refine(window, p0, prior, k)
        if not np.all(np.isfinite(p)):
            continue
        for i, (q, c, qi) in enumerate(found):
            diff = p - q
            diff[2] = math.remainder(float(diff[2]), math.tau)
            if float(diff @ np.linalg.solve(np.linalg.inv(info) + np.linalg.inv(qi), diff)) < _SAME_MINIMUM:
                if cost < c:
                    found[i] = (p, cost, info)
                break
        else:
            found.append((p, cost, info))
    found.sort(key=lambda f: f[1])
    best_x, _ = _residuals(window, found[0][0])
    n = len(window)
    # A fit worse than its noise (noise understated, or drift within the window) widens everything.
    # The scale is the residuals' MAD, not the kernel-weighted sum: Cauchy weights shrink a
    # tenfold-understated noise to a factor of about 5 instead of 100, and the MAD ignores outliers.
    factor = max(1.0, (_MAD_TO_SIGMA * float(np.median(np.abs(best_x)))) ** 2 * n / max(n - 3, 1))
    costs = np.array([c for _, c, _ in found])
    logw = -(costs - costs[0]) / (2.0 * factor)
    weights = np.exp(logw) / np.exp(logw).sum()
    hyps = tuple(
        Hypothesis(p[:2].copy(), float(p[2]), c, np.asarray(np.linalg.inv(info) * factor), window.origin.copy())
        for p, c, info in found
    )  # fmt: skip
    return Initialisation(hyps, tuple(float(w) for w in weights), factor, len(window))

"""A window of ranges and rigid placements of the LV's DR track on it: the records and their statistics.

:mod:`coopnav.estimators.hypotheses` searches a :class:`RangeWindow` for every
placement the ranges allow; the graph's branch guard and the EKF judge states
against the same window with :func:`fits`, :func:`range_cost`,
:func:`posterior_weights` and :func:`variance_factor_bound`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import chdtri, ndtri
from scipy.stats import beta

from coopnav.errors import EstimatorError
from coopnav.frames import FloatArray
from coopnav.models.robust import CAUCHY_K, MAD_TO_SIGMA, cauchy

#: Chi-square(3) at 0.99: two minima closer than this in Mahalanobis distance are one.
SAME_MINIMUM = 11.34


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


def turn_matrix(phi: float) -> FloatArray:
    """The 2x2 matrix turning (north, east) vectors by ``phi`` (rad, towards east)."""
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
        return np.asarray(self.shift + d @ (turn_matrix(self.rotation) - np.eye(2)).T)

    def correction_covariance(self, lv: FloatArray) -> FloatArray:
        """The 2x2 covariance of :meth:`correction` at ``lv``."""
        d = np.asarray(lv, dtype=np.float64) - self.origin
        turned = turn_matrix(self.rotation) @ np.array([-d[1], d[0]])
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

    def unmoved(self) -> int | None:
        """The index of the minimum that is the window's own placement (no shift, no turn), if one is.

        The nearest minimum to the identity in its own Mahalanobis distance, if within
        the distance two minima are merged at; every other minimum survived that merge,
        so it is another branch, however long the ring's tangent makes the covariances.
        """
        if not self.hypotheses:
            return None
        dist = []
        for h in self.hypotheses:
            x = np.array([h.shift[0], h.shift[1], math.remainder(h.rotation, math.tau)])
            dist.append(float(x @ np.linalg.solve(h.covariance, x)))
        i = int(np.argmin(dist))
        return i if dist[i] < SAME_MINIMUM else None

    def alternatives(self, probability: float) -> tuple[Hypothesis, ...]:
        """The placements other than the best whose probability exceeds ``probability``."""
        return tuple(h for h, w in zip(self.hypotheses[1:], self.weights[1:], strict=True) if w > probability)

    def spread(self, lv: FloatArray, probability: float, *, own: bool = True) -> FloatArray:
        """The second moment about the best's correction at ``lv`` of every plausible placement (2x2).

        What an honest covariance for the best's correction is when others remain
        plausible: each one's own covariance plus its squared distance, weighted.
        ``own=False`` leaves the placements' own covariances out (a filter adds the
        spread to its own covariance).
        """
        best_c = self.best.correction(lv)
        kept = [(h, w) for h, w in zip(self.hypotheses, self.weights, strict=True) if w > probability or h is self.best]
        total = sum(w for _, w in kept)
        out = np.zeros((2, 2))
        for h, w in kept:
            d = h.correction(lv) - best_c
            out += (w / total) * ((h.correction_covariance(lv) if own else 0.0) + np.outer(d, d))
        return out


def posterior_weights(costs: FloatArray, variance_factor: float) -> tuple[float, ...]:
    """Placements' posterior probabilities from their costs: ``exp(-cost / (2 f))``, normalised."""
    c = np.asarray(costs, dtype=np.float64)
    logw = -(c - float(np.min(c))) / (2.0 * variance_factor)
    w = np.exp(logw)
    return tuple(float(x) for x in w / w.sum())


def mad_factor(median_abs: float, n: int) -> float:
    """The variance factor from the median absolute normalised residual of ``n``, three unknowns fitted."""
    return (MAD_TO_SIGMA * median_abs) ** 2 * n / max(n - 3, 1)


@functools.lru_cache(maxsize=1024)
def variance_factor_bound(n: int, probability: float) -> float:
    """A bound on the ``probability`` quantile of the MAD variance factor when the noise is as stated.

    Not the chi-square's: the MAD is a third as efficient, so over 40 ranges its 99 % point
    is 2.3 (this bound: 2.4), not 1.6 (a calibrated log's last window, 1.62, was called
    inconsistent). The
    median of ``n`` absolute normalised residuals is at most their order statistic
    ``k = n // 2 + 1``; that of ``n`` uniforms is ``Beta(k, n - k + 1)``, and ``|x|`` of a
    standard normal is ``u`` at ``ndtri((1 + u) / 2)``. So the bound is conservative:
    simulated, it is exceeded 0.6 % of the time over 40 ranges and 0.2 % over 6.

    Args:
        n: Ranges in the window.
        probability: The quantile, e.g. 0.99.

    Returns:
        The bound (at least 1, as the factor is). Cached: a pure function of a window size
        and a probability, asked at every estimate (scipy's ``beta.ppf`` costs ~1 ms a call).
    """
    k = n // 2 + 1
    u = float(beta.ppf(probability, k, n - k + 1))
    return max(1.0, mad_factor(float(ndtri((1.0 + u) / 2.0)), n))


def fits(window: RangeWindow, probability: float, variance_factor: float = 1.0, k: float = CAUCHY_K) -> bool:
    """Whether the LV positions as the window holds them fit its ranges.

    Their robust cost (no prior) is within the chi-square quantile at ``1 - probability``
    with one degree of freedom per range, times the variance factor (the Cauchy cost
    never exceeds the squared one).
    """
    bound = variance_factor * float(chdtri(len(window), probability))
    return range_cost(window, np.zeros_like(window.lv), k) <= bound


def range_cost(window: RangeWindow, corrections: FloatArray, k: float = CAUCHY_K) -> float:
    """The robust range cost (no prior) of given corrections to the window's LV positions.

    The same Cauchy cost :func:`~coopnav.estimators.hypotheses.initialise` minimises, so a state's cost on a window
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
    return float(np.sum(cauchy(x, k)[0]))

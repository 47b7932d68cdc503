"""Whether a covariance is honest: NEES, the 95 % ellipse's coverage, and the interval of a mean NEES.

For a consistent estimator the error ``e`` of a 2-D estimate with covariance
``C`` makes ``NEES = e^T C^-1 e`` chi-square with 2 degrees of freedom. Two
numbers follow from that law, and every benchmark reports both:

* the **coverage** of the ``p`` ellipse: the fraction of estimates whose error
  lies inside ``{e : e^T C^-1 e <= q_p}``, with ``q_p`` the chi-square(2)
  ``p``-quantile. Chi-square(2) is the exponential law of mean 2, so
  ``q_p = -2 ln(1 - p)`` (5.991 for 95 %); an honest covariance covers ``p``.
* the **interval of a mean NEES**: the sum of ``n`` independent NEES is
  chi-square with ``2 n`` degrees of freedom, so their mean lies in
  ``[chi2_{2n}((1 - p) / 2), chi2_{2n}((1 + p) / 2)] / n`` with probability
  ``p`` (Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to
  Tracking and Navigation*, 2001, Sec. 5.4.2). Only independent estimates
  count in ``n``: a filter's estimates along one run share their errors, so a
  benchmark counts one estimate per run (its last) there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from coopnav.errors import ConfigError
from coopnav.frames import ArrayLike, FloatArray
from coopnav.messages import RelativeEstimate

#: Degrees of freedom of a horizontal (north, east) error.
DOF = 2
#: The confidence every benchmark reports its coverage and interval at.
CONFIDENCE = 0.95


def nees(estimate: RelativeEstimate, truth: ArrayLike) -> float:
    """Normalised estimation error squared of an estimate against the truth (2 on average if honest).

    ``(c_hat - c)^T C^-1 (c_hat - c)``: chi-square with 2 degrees of freedom for a
    consistent estimator, so a mean far above 2 says its covariance is too small.

    Args:
        estimate: The estimate, with its covariance.
        truth: The true ``(north, east)``.

    Returns:
        The NEES, ``inf`` where the covariance is singular (it claims exactness).
    """
    err = estimate.offset - np.asarray(truth, dtype=np.float64)
    cov = estimate.cov
    if np.linalg.det(cov) <= 0.0:
        return float("inf")
    return float(err @ np.linalg.solve(cov, err))


def _probability(p: float) -> float:
    if not 0.0 < p < 1.0:
        raise ConfigError(f"confidence {p!r} must lie strictly between 0 and 1")
    return p


def ellipse_quantile(p: float = CONFIDENCE) -> float:
    """The NEES on the boundary of the ``p`` ellipse: the chi-square(2) ``p``-quantile, ``-2 ln(1 - p)``.

    Args:
        p: The ellipse's probability, in (0, 1).

    Returns:
        The quantile (5.991 for 0.95).
    """
    return -2.0 * math.log1p(-_probability(p))


def ellipse_coverage(nees_values: ArrayLike, p: float = CONFIDENCE) -> float:
    """The fraction of estimates whose error lies inside their covariance's ``p`` ellipse.

    Args:
        nees_values: NEES of each estimate, 1-D and non-empty; ``inf`` (a singular
            covariance that misses) counts as outside.
        p: The ellipse's probability.

    Returns:
        The fraction covered, in [0, 1] (``p`` for an honest covariance).

    Raises:
        ConfigError: If there are no values or one is NaN.
    """
    v = _values(nees_values)
    return float(np.count_nonzero(v <= ellipse_quantile(p)) / v.size)


def mean_nees_interval(n: int, p: float = CONFIDENCE, dof: int = DOF) -> tuple[float, float]:
    """The two-sided ``p`` interval of the mean of ``n`` independent NEES of a consistent estimator.

    Args:
        n: Independent estimates averaged (>= 1).
        p: The interval's probability.
        dof: Each NEES's degrees of freedom (2 for a horizontal error).

    Returns:
        ``(low, high)``: chi-square with ``dof * n`` degrees of freedom at ``(1 -/+ p) / 2``, over ``n``.

    Raises:
        ConfigError: If ``n`` or ``dof`` is below 1.
    """
    if n < 1 or dof < 1:
        raise ConfigError(f"n={n}, dof={dof}: a mean needs at least one estimate of at least one dimension")
    tail = (1.0 - _probability(p)) / 2.0
    k = dof * n
    return float(chi2.ppf(tail, k)) / n, float(chi2.ppf(1.0 - tail, k)) / n


def _values(nees_values: ArrayLike) -> FloatArray:
    v = np.asarray(nees_values, dtype=np.float64).reshape(-1)
    if not v.size or np.isnan(v).any():
        raise ConfigError(f"{v.size} NEES values with {int(np.isnan(v).sum())} NaN; give a non-empty series of numbers")
    return v


@dataclass(frozen=True, slots=True)
class Consistency:
    """A set of NEES summarised: mean, its chi-square interval, and the ellipse's coverage.

    Attributes:
        n: Independent estimates in the mean.
        mean_nees: Their mean NEES (``inf`` if any covariance was singular and missed).
        interval: ``(low, high)`` where a consistent estimator's mean lies with probability :data:`CONFIDENCE`.
        coverage: The fraction inside their :data:`CONFIDENCE` ellipse.
    """

    n: int
    mean_nees: float
    interval: tuple[float, float]
    coverage: float

    @classmethod
    def of(cls, nees_values: ArrayLike) -> Consistency:
        """Summarise independent NEES (one per run, say).

        Args:
            nees_values: The NEES, non-empty, no NaN.

        Returns:
            The summary.
        """
        v = _values(nees_values)
        return cls(int(v.size), float(v.mean()), mean_nees_interval(int(v.size)), ellipse_coverage(v))

    @property
    def consistent(self) -> bool:
        """Whether the mean NEES lies inside its interval."""
        return self.interval[0] <= self.mean_nees <= self.interval[1]

    def as_dict(self, prefix: str = "") -> dict[str, float | int | bool | list[float]]:
        """The summary as result-file fields, ``{prefix}nees_mean`` and so on (JSON-ready: ``inf`` kept)."""
        return {f"{prefix}n": self.n, f"{prefix}nees_mean": self.mean_nees,
                f"{prefix}nees_interval": list(self.interval), f"{prefix}coverage_95": self.coverage,
                f"{prefix}consistent": self.consistent}  # fmt: skip

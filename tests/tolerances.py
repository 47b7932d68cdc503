"""Numeric tolerances derived from the problem, the reasoning written once.

A test that compares floats passes on every CPU (Intel, AMD, ARM; any BLAS
kernel, any thread count) only if its bound follows from the computation, not
from one machine's last digits. Four kinds of bound:

* :func:`solver_tolerance`: an iterative solver stopped by a cost-decrease rule.
  GTSAM's optimisers stop when an iteration lowers the cost ``J`` by less than
  ``rel_tol * J`` or ``abs_tol``. Near a minimum the cost is the quadratic
  ``J* + 1/2 dx^T Sigma^-1 dx`` (``Sigma`` the posterior covariance), and a
  solver that at least halves its distance to the minimum each iteration
  (Gauss-Newton near a small-residual minimum, which ``polish`` ends with) stops
  with ``J - J*`` no larger than its last decrease. Of every ``dx`` with
  ``1/2 dx^T Sigma^-1 dx <= dJ``, the largest move of a linear function
  ``a^T x`` is ``sqrt(2 dJ) * sqrt(a^T Sigma a)``: the function's own posterior
  sigma times ``sqrt(2 dJ)``. Two solutions of one graph, each within that of
  the minimum, are within twice it of each other.
* :func:`float_tolerance`: a closed form or an accumulation in float64. Each
  rounded operation errs by at most ``eps/2`` of its result, so ``n`` of them on
  values of size ``scale`` err by at most ``n * eps * scale`` (the standard
  worst-case bound for a recursive sum, with room), times the condition number
  where a solve amplifies it (:func:`range_dilution` for a fix from ranges); a
  transcendental function counts :data:`LIBM_ULPS`.
* :func:`forward_difference_tolerance`: a numerical derivative's truncation
  (``|f''| h / 2``) plus its two evaluations' rounding over ``h``.
* :func:`monte_carlo_tolerance`: a mean of ``n`` independent draws lies within
  ``z`` standard errors of its expectation but for a two-sided probability of
  ``erfc(z / sqrt(2))``; :data:`Z_MONTE_CARLO` makes that one in a million, so a
  reseeded run would still pass.
"""

from __future__ import annotations

import math

import numpy as np

#: float64's machine epsilon (the spacing of floats at 1).
EPS = float(np.finfo(np.float64).eps)
#: How many ulps a transcendental function (sin, cos, atan2, log1p) may be off: numpy's SIMD loops
#: (SVML on AVX-512 CPUs) promise 4, glibc's 1, and which one runs depends on the CPU.
LIBM_ULPS = 4
#: z-score of a Monte Carlo bound: a two-sided false alarm of erfc(5 / sqrt(2)) = 5.7e-7.
Z_MONTE_CARLO = 5.0


def solver_tolerance(
    sigma: float, cost: float, rel_tol: float, abs_tol: float = 0.0, *, n_terms: int = 1, solutions: int = 1
) -> float:
    """How far a stopping rule lets a linear function of the solution sit from the minimum's.

    Args:
        sigma: The function's posterior one-sigma at the minimum (for a node's position: the
            square root of its marginal covariance's largest eigenvalue).
        cost: The cost at the minimum (GTSAM's ``graph.error``: half the whitened chi-square).
        rel_tol: The relative cost-decrease stopping rule.
        abs_tol: The absolute cost-decrease stopping rule (it dominates on an exact fit, cost 0).
        n_terms: How many factors the cost sums: its rounding, ``n_terms * eps * cost``, hides
            any smaller decrease, so a ``rel_tol`` below that stops no closer than it.
        solutions: 1 to compare with the exact minimum; 2 to compare two solver runs.

    Returns:
        The bound, in the units of ``sigma``.
    """
    last_decrease = max(max(rel_tol, n_terms * EPS) * cost, abs_tol)
    return solutions * sigma * math.sqrt(2.0 * last_decrease)


def float_tolerance(scale: float, n_ops: int, condition: float = 1.0) -> float:
    """The worst-case rounding of ``n_ops`` float64 operations on values of size ``scale``.

    Args:
        scale: The size of the values handled (not of the result: a difference of two
            large numbers keeps their rounding).
        n_ops: How many rounded operations lie on the longest path to the result.
        condition: How much a solve amplifies relative input error (1 for sums and products).

    Returns:
        The bound, in the units of ``scale``.
    """
    return n_ops * EPS * condition * scale


def monte_carlo_tolerance(std: float, n: int, z: float = Z_MONTE_CARLO) -> float:
    """How far a mean of ``n`` independent draws of standard deviation ``std`` may fall from its expectation.

    Args:
        std: One draw's standard deviation.
        n: The number of draws.
        z: The z-score (:data:`Z_MONTE_CARLO` by default).

    Returns:
        ``z`` standard errors of the mean.
    """
    return z * std / math.sqrt(n)


def fraction_tolerance(q: float, n: int, z: float = Z_MONTE_CARLO) -> float:
    """How far the fraction of ``n`` independent events of probability ``q`` may fall from ``q``.

    Args:
        q: The events' probability.
        n: The number of draws.
        z: The z-score (:data:`Z_MONTE_CARLO` by default).

    Returns:
        ``z`` standard errors of a Bernoulli mean, ``sqrt(q (1 - q) / n)``.
    """
    return monte_carlo_tolerance(math.sqrt(q * (1.0 - q)), n, z)


def std_tolerance(sigma: float, n: int, z: float = Z_MONTE_CARLO) -> float:
    """How far the standard deviation of ``n`` normal draws of ``sigma`` may fall from ``sigma``.

    Args:
        sigma: The draws' standard deviation.
        n: The number of draws.
        z: The z-score (:data:`Z_MONTE_CARLO` by default).

    Returns:
        ``z`` standard errors of a normal sample's standard deviation, ``sigma / sqrt(2 (n - 1))``.
    """
    return monte_carlo_tolerance(sigma / math.sqrt(2.0), n - 1, z)


def range_dilution(points: np.ndarray, c: np.ndarray, dz: np.ndarray) -> float:
    """How much a fix from slant ranges to ``points`` amplifies a range error: its condition.

    The fix ``c`` solves ``|points_i - c|^2 + dz_i^2 = r_i^2``; to first order a range error
    ``dr`` moves it by ``(G^T G)^-1 G^T dr`` (``G``: the ranges' unit gradients in ``c``), at
    most the square root of ``(G^T G)^-1``'s largest eigenvalue per metre of range error.

    Args:
        points: The range ends (test points), ``(K, 2)``.
        c: The fix, ``(2,)``.
        dz: Each range's depth difference, ``(K,)``.

    Returns:
        The dilution of precision (1 or more; infinite if the ranges fix no point).
    """
    diff = c - points
    r = np.sqrt(np.sum(diff * diff, axis=-1) + dz * dz)
    seen = r > 0.0  # a range of zero (the fix on its end) has no direction
    g = diff[seen] / r[seen, None]
    weakest = float(np.linalg.eigvalsh(g.T @ g).min())
    return 1.0 / math.sqrt(weakest) if weakest > 0.0 else math.inf


def forward_difference_tolerance(step: float, value: float, curvature: float, n_ops: int = 1) -> float:
    """How far ``(f(x + h) - f(x)) / h`` may fall from ``f'(x)``: truncation plus rounding.

    Taylor's remainder leaves ``|f''| h / 2``; each of the two values carries up to
    :func:`float_tolerance` of rounding (``n_ops`` operations on the size of the values
    ``f`` is computed from), divided by ``h``.

    Args:
        step: ``h``.
        value: A bound on the values ``f`` is computed from near ``x`` (not on ``f``: a
            residual near zero keeps its terms' rounding).
        curvature: A bound on ``|f''|`` near ``x``.
        n_ops: How many rounded operations one evaluation of ``f`` takes.

    Returns:
        The bound, in the units of ``f / x``.
    """
    return 0.5 * curvature * step + 2.0 * float_tolerance(value, n_ops) / step

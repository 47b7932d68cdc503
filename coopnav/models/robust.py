"""The Cauchy M-estimator, written once: its cost and its reweighting weight.

``rho(x) = k^2 log(1 + (x / k)^2)`` on a whitened residual ``x`` (chi-square
units: ``rho ~ x^2`` for small ``x``), with the iteratively-reweighted
least-squares weight ``w(x) = rho'(x) / (2 x) = 1 / (1 + (x / k)^2)``. GTSAM's
Cauchy kernel is the same function (half of it: its error is half a chi-square).
"""

from __future__ import annotations

import numpy as np

from coopnav.frames import ArrayLike, FloatArray

#: A normal sample's median absolute deviation times this is its sigma (1 / the 75 % point).
MAD_TO_SIGMA = 1.4826

#: Cauchy's width (in sigmas) for 95 % asymptotic efficiency on Gaussian residuals.
CAUCHY_K = 2.3849


def cauchy(x: ArrayLike, k: float = CAUCHY_K) -> tuple[FloatArray, FloatArray]:
    """The Cauchy cost and IRLS weight of each whitened residual.

    Args:
        x: Whitened residuals, any shape.
        k: The kernel's width in sigmas.

    Returns:
        ``(cost, weight)``, each of ``x``'s shape.
    """
    u = (np.asarray(x, dtype=np.float64) / k) ** 2
    return k * k * np.log1p(u), 1.0 / (1.0 + u)

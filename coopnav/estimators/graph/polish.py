"""A graph's minimum from a nearby start: the final solve every mode ends with.

Levenberg-Marquardt run to a 1e-12 relative cost change (not GTSAM's default
1e-5), then a few undamped Gauss-Newton steps: see :func:`polish` for why.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gtsam

#: The final solves' stopping rule: relative and absolute cost decrease.
LM_TOL = 1e-12
_LM_MAX_ITERATIONS = 100
#: Gauss-Newton polish: a few steps, as it converges quadratically from Levenberg-Marquardt's end.
_GN_MAX_ITERATIONS = 5
#: Relative cost growth still counted as rounding (the cost is a sum of ~1e4 terms near 1).
ROUNDING = 1e-9


def tight_lm() -> Any:
    """Levenberg-Marquardt run to the minimum, not GTSAM's default 1e-5 relative cost change."""
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(LM_TOL)
    params.setAbsoluteErrorTol(LM_TOL)
    params.setMaxIterations(_LM_MAX_ITERATIONS)
    return params


Proxy = Callable[[gtsam.NonlinearFactorGraph, gtsam.Values], gtsam.NonlinearFactorGraph]


def polish(graph: gtsam.NonlinearFactorGraph, start: gtsam.Values, proxy: Proxy | None = None) -> gtsam.Values:
    """The graph's minimum from a nearby start: tight Levenberg-Marquardt, then Gauss-Newton steps.

    Near the minimum these graphs are badly conditioned (a common rotation of
    both tracks is held only by the loose heading priors), and Levenberg-Marquardt
    stalls there with its damping at the upper bound wherever it happens to
    arrive: from two starts, micrometres to a tenth of a millimetre apart.
    Undamped Gauss-Newton steps (QR) from there reach the same minimum from
    any nearby start (measured within 0.4 um); they are kept only if the cost
    did not grow beyond rounding.

    With a ``proxy`` (the graph with its Python factors made built-in at the start's
    values of some variables: the incremental graphs' odometry scale unknowns), the
    Levenberg-Marquardt stage runs on the proxy, whose stalls cost C++ time only (a
    straight run's restarts spent 170 of 247 s in the Python factors), and the
    Gauss-Newton steps on the graph itself take the held variables to the joint
    minimum from there (the graph is nearly linear in them).

    Args:
        graph: The factors.
        start: A start near the minimum.
        proxy: ``(graph, values) -> graph`` for the Levenberg-Marquardt stage, if any.

    Returns:
        The minimum.
    """
    first = graph if proxy is None else proxy(graph, start)
    return gauss_newton(graph, gtsam.LevenbergMarquardtOptimizer(first, start, tight_lm()).optimize())


def gauss_newton(graph: gtsam.NonlinearFactorGraph, start: gtsam.Values) -> gtsam.Values:
    """Undamped Gauss-Newton (QR) from a nearby start, each step linearised and solved from here.

    Stops when the cost falls by less than ``LM_TOL`` (relative or absolute) and keeps a
    step only if the cost did not grow beyond ``ROUNDING``. Driven from Python, not by
    GTSAM's ``GaussNewtonOptimizer``: on a graph with Python ``CustomFactor`` s (the
    odometry scale unknowns) that took about 25 s a step on a 1 h, 8-vehicle fleet log,
    where one linearisation and one QR elimination take about 0.6 s each.

    Args:
        graph: The factors.
        start: A start near the minimum.

    Returns:
        The minimum.
    """
    values, cost = start, graph.error(start)
    for _ in range(_GN_MAX_ITERATIONS):
        linear = graph.linearize(values)
        delta = linear.eliminateMultifrontal(gtsam.Ordering.OrderingType.COLAMD, gtsam.EliminateQR).optimize()
        stepped = values.retract(delta)
        new = graph.error(stepped)
        if new > cost * (1.0 + ROUNDING):
            break
        converged = cost - new <= LM_TOL * cost + LM_TOL
        values, cost = stepped, new
        if converged:
            break
    return values

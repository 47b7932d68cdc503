"""GTSAM's "indeterminate linear system" as an :class:`~coopnav.errors.EstimatorError`.

GTSAM raises a bare ``RuntimeError`` with a many-line message when a variable
is not fixed by its factors: a prior so wide that it leaves the gauge free, or
noise so wide that nothing constrains a pose. That is a user's setting (or a
log too thin to fix the graph), so the graph estimators' public methods turn
it into a one-line ``EstimatorError``; other ``RuntimeError``s are bugs and pass.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from coopnav.errors import EstimatorError

P = ParamSpec("P")
R = TypeVar("R")

_INDETERMINATE = "Indeterminate linear system"
_SYMBOL = re.compile(r"Symbol: (\w+)")


def is_indeterminate(err: RuntimeError) -> bool:
    """Whether a GTSAM error is its indeterminate linear system (a variable its factors leave free)."""
    return _INDETERMINATE in str(err)


def indeterminate_is_estimator_error(method: Callable[P, R]) -> Callable[P, R]:
    """Wrap a graph estimator's public method so GTSAM's indeterminate system is an ``EstimatorError``.

    Args:
        method: The method.

    Returns:
        The wrapped method.
    """

    @functools.wraps(method)
    def wrapped(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return method(*args, **kwargs)
        except RuntimeError as err:
            if not is_indeterminate(err):
                raise
            found = _SYMBOL.search(str(err))
            near = f" near {found.group(1)}" if found else ""
            raise EstimatorError(
                f"the factor graph is indeterminate{near}: these settings and this log do not fix every "
                "pose; narrow the [estimator] prior and odometry sigmas (a wide prior.origin_sigma_m frees the gauge)"
            ) from None

    return wrapped

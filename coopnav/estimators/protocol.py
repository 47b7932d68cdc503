"""The one interface every estimator satisfies, and the pair of vehicles a relative one relates.

Pair graph, fleet graph, pair EKF, beacon EKF and closed form all satisfy
:class:`Estimator`: callers (the log pipeline, the onboard controller, the
simulator, the benchmarks) feed it messages and ask for estimates, and look
estimators up by name in :mod:`coopnav.estimators.registry`, never by class.

An estimate no range has constrained (before the first correction, or from an
estimator whose geometry never allowed one) carries ``status="prior"``: zero
with the prior's covariance. Callers count corrections as the estimates whose
status is not ``"prior"``, never the estimates themselves, so a no-op scores
as one. An estimator may say why it made none (:class:`ExplainsIdle`);
:func:`idle_reason` gives its reason, or a generic one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from coopnav.errors import ConfigError
from coopnav.messages import Message, RelativeEstimate


class Estimator(Protocol):
    """An estimator of a relative (or beacon-referenced) navigation correction.

    Attributes:
        smoothed: Whether :meth:`estimate` is smoothed (every range informs
            every time: batch solvers) or filtered (what the vehicle had then).
    """

    smoothed: bool

    @property
    def ranges_used(self) -> int:
        """Ranges that informed the estimate (gated, refused or waiting ones excluded)."""
        ...

    def add(self, msg: Message) -> bool:
        """Take one message of the stream.

        Returns:
            Whether it is used (a range waiting for DR to reach its time counts);
            the reason for any that is not is counted by the estimator.
        """
        ...

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The correction at ``t`` (default: the newest data's time), with its covariance.

        Before any data, and before any range constrains it, this is the prior: zero,
        ``status="prior"`` and the prior's covariance (never a zero covariance, never
        an exception); ``tests/hostile/test_api.py`` holds every registered estimator to it.
        """
        ...

    def finalize(self) -> None:
        """Offline, at the end of a log: bring the result to its minimum (a no-op for filters)."""
        ...


@runtime_checkable
class ExplainsIdle(Protocol):
    """An estimator that can say why it has made no correction (optional beside :class:`Estimator`)."""

    def idle_reason(self) -> str | None:
        """Why no estimate so far is a correction, in a line (``None`` once one is)."""
        ...


@runtime_checkable
class DatesItsFix(Protocol):
    """An estimator whose correction holds still between solves and can say since when (optional).

    One whose covariance does not grow with travel (the closed form:
    :attr:`~coopnav.estimators.registry.EstimatorSpec.drift_in_covariance` false) leaves
    the drift to the planner, which must count it from the oldest range the correction
    rests on: a correction solved now from a range taken ten minutes ago carries ten
    minutes of DR drift, whatever its covariance says.
    """

    def fix_time(self) -> float | None:
        """The time of the oldest range the newest correction rests on (``None``: no correction yet)."""
        ...


#: The reason given for an estimator that made no correction and does not say why.
GENERIC_IDLE_REASON = "no range constrained any estimate (every estimate is the prior's)"


def idle_reason(estimator: Estimator) -> str:
    """Why an estimator made no correction: its own reason if it gives one, else :data:`GENERIC_IDLE_REASON`.

    Args:
        estimator: An estimator whose estimates are all ``status="prior"``.

    Returns:
        One line.
    """
    own = estimator.idle_reason() if isinstance(estimator, ExplainsIdle) else None
    return own or GENERIC_IDLE_REASON


@dataclass(frozen=True, slots=True)
class Pair:
    """Which two vehicles an estimator relates.

    Attributes:
        fv: The follower (whose own DR the estimator runs on).
        lv: The leader (whose reported or logged DR is corrected).
    """

    fv: str = "fv"
    lv: str = "lv"

    def __post_init__(self) -> None:
        if not self.fv or not self.lv or self.fv == self.lv:
            raise ConfigError(f"fv={self.fv!r}, lv={self.lv!r}: name two different vehicles")

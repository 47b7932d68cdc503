"""A toy estimator for tests that register one: the protocol and nothing else.

Imported by test modules as ``toy_estimator`` (its folder is on the test path,
as ``parallel_jobs`` is).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from coopnav.estimators.protocol import Pair
from coopnav.messages import Message, RangeMeasurement, RelativeEstimate

#: The toy's constant correction (m): the LV is 2 m north and 3 m west of where it reports.
OFFSET = (2.0, -3.0)


@dataclass(frozen=True, slots=True)
class ToyConfig:
    """The toy's config: only the pair every estimator config has."""

    pair: Pair = field(default_factory=Pair)


class ToyEstimator:
    """Every range of its pair counts as used; the correction is the constant :data:`OFFSET`."""

    def __init__(self, config: ToyConfig) -> None:
        self.config = config
        self.smoothed = False
        self.added: list[Message] = []
        self.asked: list[float | None] = []
        self._ranges = 0

    @property
    def ranges_used(self) -> int:
        """Every range of the stream."""
        return self._ranges

    def add(self, msg: Message) -> bool:
        """Keep every message (all are used)."""
        self.added.append(msg)
        self._ranges += isinstance(msg, RangeMeasurement)
        return True

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        """The constant correction, with a zero covariance."""
        self.asked.append(t)
        return RelativeEstimate(0.0 if t is None else t, *OFFSET, (0.0, 0.0, 0.0, 0.0))

    def finalize(self) -> None:
        """Nothing to bring to a minimum."""


#: Every toy the registry built, newest last (the controller's estimator, without naming its class).
BUILT: list[ToyEstimator] = []


def build(config: ToyConfig) -> ToyEstimator:
    """The registry's factory: a new toy, remembered in :data:`BUILT`."""
    BUILT.append(ToyEstimator(config))
    return BUILT[-1]

"""What ``coopnav bench`` hands every benchmark runner besides the results directory."""

from __future__ import annotations

from dataclasses import dataclass, field

from coopnav import validate
from coopnav.parallel import ParallelConfig


@dataclass(frozen=True, slots=True)
class BenchOptions:
    """The options of one ``coopnav bench`` invocation.

    Attributes:
        parallel: Where a benchmark's independent runs (seeds, swept values,
            missions) go: ``--executor``, ``--workers``, ``--ray-address``. A
            benchmark with nothing to spread (one run, or one timed process)
            ignores it.
        hours: ``--hours``: the mission length a benchmark with long logs scales its logs to
            (``speed``: the 24 h log becomes this long, every other log in proportion), for a
            quick run while developing; ``None``: the benchmark's own lengths.
        missions: ``--missions``: ``ftl`` also flies a Monte Carlo of this many randomised
            missions (``None``: none).
        groups: ``--groups``: ``robustness`` runs only these case groups (``None``: all).
        stride: ``--stride``: ``robustness`` runs every ``stride``-th case of each group
            (``None``: all; :mod:`benchmarks.robustness_selection`).
    """

    parallel: ParallelConfig = field(default_factory=ParallelConfig)
    hours: float | None = None
    missions: int | None = None
    groups: tuple[str, ...] | None = None
    stride: int | None = None

    def __post_init__(self) -> None:
        if self.hours is not None:
            validate.positive("hours", self.hours, "h")
        if self.missions is not None:
            validate.int_at_least("missions", self.missions, 1)
        if self.stride is not None:
            validate.int_at_least("stride", self.stride, 1)

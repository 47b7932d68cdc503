"""What ``coopnav bench`` hands every benchmark runner besides the results directory."""

from __future__ import annotations

from dataclasses import dataclass, field

from coopnav.parallel import ParallelConfig


@dataclass(frozen=True, slots=True)
class BenchOptions:
    """The options of one ``coopnav bench`` invocation.

    Attributes:
        parallel: Where a benchmark's independent runs (seeds, swept values,
            missions) go: ``--executor``, ``--workers``, ``--ray-address``. A
            benchmark with nothing to spread (one run, or one timed process)
            ignores it.
    """

    parallel: ParallelConfig = field(default_factory=ParallelConfig)

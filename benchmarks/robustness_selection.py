"""A reproducible part of ``coopnav bench robustness``: chosen groups, every ``stride``-th case of each.

The whole benchmark flies 143 logs through every estimator (hours on a shared
machine). A selection keeps the named groups and, within each, the cases whose
index in the group's own order (offsets, then bearings:
:func:`benchmarks.robustness_cases.specs`) is a multiple of ``stride``. The
same selection always picks the same cases with the same seeds, so a partial
run is repeatable, and the results name it (:meth:`Selection.describe`) so it
is never mistaken for the whole benchmark. A stride prime to the 8 bearings
(such as 7) walks across both the offsets and the bearings; a multiple of 8
would keep one bearing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from benchmarks import robustness_cases as rc
from coopnav import validate
from coopnav.errors import ConfigError


@dataclass(frozen=True, slots=True)
class Selection:
    """Which cases of the benchmark run.

    Attributes:
        groups: Keys of :data:`benchmarks.robustness_cases.GROUPS`, in the benchmark's order.
        stride: Keep each group's cases whose index in the group is a multiple of this (1: all).
    """

    groups: tuple[str, ...] = rc.GROUPS
    stride: int = 1

    def __post_init__(self) -> None:
        unknown = [g for g in self.groups if g not in rc.GROUPS]
        if unknown:
            raise ConfigError(f"groups: {unknown[0]!r} is not a robustness group; choose from {list(rc.GROUPS)}")
        if not self.groups:
            raise ConfigError(f"groups: empty; name at least one of {list(rc.GROUPS)}")
        validate.int_at_least("stride", self.stride, 1)

    @classmethod
    def of(cls, groups: Sequence[str] | None, stride: int | None) -> Selection:
        """A selection from the command line's values, its groups in the benchmark's order (``None``: all)."""
        named = cls(rc.GROUPS if groups is None else tuple(groups), 1 if stride is None else stride)
        return cls(tuple(g for g in rc.GROUPS if g in named.groups), named.stride)

    def pick(self, specs: Sequence[rc.Spec]) -> list[rc.Spec]:
        """The selected cases, in the given order."""
        index: dict[str, int] = {}
        out = []
        for s in specs:
            i = index.get(s.group, 0)
            index[s.group] = i + 1
            if s.group in self.groups and i % self.stride == 0:
                out.append(s)
        return out

    def describe(self, picked: int, total: int) -> dict[str, object]:
        """What ``robustness.json`` records of it: the groups, the stride, how many cases of how many.

        ``whole`` is true only when every case of the benchmark ran.
        """
        return {"whole": picked == total, "groups": list(self.groups), "stride": self.stride, "cases": picked,
                "of": total}  # fmt: skip

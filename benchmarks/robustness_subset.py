"""A quick subset of ``coopnav bench robustness`` for chosen estimators: numbers before and after a change.

Runs the named estimators on the groups' cases at a few offsets and bearings
(default: offsets 20 and 100 m at 0, 135 and 270 deg, six cases a group), in one
process, and prints per case the final error, RMSE, final NEES, the share of
estimates inside their 95 % ellipse and the final status, then per group and
estimator the median final error and RMSE, the mean final NEES with its
chi-square 95 % interval for that many cases, and the wall time. It writes no
result file: the committed ``robustness.md`` comes from the whole benchmark.

Usage::

    python -m benchmarks.robustness_subset fg-isam2,fg-fixed-lag [turning,raster]
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from benchmarks import robustness_cases as rc
from benchmarks.estimators_bench import PAIR, run_estimator
from coopnav.consistency import Consistency, ellipse_quantile
from coopnav.estimators import registry
from coopnav.eval import nees

OFFSETS_M = (20.0, 100.0)
BEARINGS_DEG = (0.0, 135.0, 270.0)
GROUPS = ("turning", "raster")


@dataclass(frozen=True, slots=True)
class Row:
    """One estimator on one case."""

    group: str
    final_m: float
    rmse_m: float
    nees_final: float
    inside_95: float
    crlb_m: float
    wall_s: float
    status: str


def run(names: Sequence[str], groups: Sequence[str] = GROUPS) -> dict[tuple[str, str], list[Row]]:
    """Run the estimators on the subset, printing a line per case; rows by (group, estimator)."""
    specs = [s for s in rc.specs() if s.group in groups and s.offset_m in OFFSETS_M and s.bearing_deg in BEARINGS_DEG]
    q95 = ellipse_quantile()
    out: dict[tuple[str, str], list[Row]] = {}
    for spec in specs:
        built = rc.build(spec)
        truth = built.case.truth
        for name in names:
            started = time.perf_counter()
            estimates = run_estimator(registry.make_estimator(name, PAIR), built.case)
            wall = time.perf_counter() - started
            errors = np.array([np.hypot(*(np.asarray(e.offset) - c)) for e, c in zip(estimates, truth, strict=True)])
            values = np.array([nees(e, c) for e, c in zip(estimates, truth, strict=True)])
            rmse = float(np.sqrt(np.mean(errors**2)))
            row = Row(spec.group, float(errors[-1]), rmse, float(values[-1]), float(np.mean(values <= q95)),
                      float(built.crlb_scale_m[-1]), wall, estimates[-1].status)  # fmt: skip
            out.setdefault((spec.group, name), []).append(row)
            print(f"{spec.group:8s} {spec.offset_m:5.0f} m {spec.bearing_deg:5.0f} deg {name:12s} "
                  f"final {row.final_m:7.2f} rmse {row.rmse_m:7.2f} nees {row.nees_final:8.2f} "
                  f"in95 {row.inside_95:.2f} {row.status} {wall:.1f} s", flush=True)  # fmt: skip
    return out


def summary(rows: dict[tuple[str, str], list[Row]]) -> list[str]:
    """One line per group and estimator."""
    lines = []
    for (group, name), mine in rows.items():
        c = Consistency.of([r.nees_final for r in mine])
        lo, hi = c.interval
        lines.append(f"{group:8s} {name:12s} n={len(mine)} final_med {statistics.median(r.final_m for r in mine):7.2f} "
                     f"rmse_med {statistics.median(r.rmse_m for r in mine):7.2f} nees_mean {c.mean_nees:7.2f} "
                     f"[{lo:.2f}, {hi:.2f}] in95 {np.mean([r.inside_95 for r in mine]):.2f} "
                     f"crlb_med {statistics.median(r.crlb_m for r in mine):.2f} "
                     f"wall {sum(r.wall_s for r in mine):.0f} s")  # fmt: skip
    return lines


def main(argv: Sequence[str]) -> int:
    """``names [groups]``, comma-separated."""
    if not argv:
        print(__doc__)
        return 2
    groups = argv[1].split(",") if len(argv) > 1 else GROUPS
    print("\n".join(["", *summary(run(argv[0].split(","), groups))]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

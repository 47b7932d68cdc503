"""Does the reproduction show what the thesis concluded (Ch. V.E-F)?

Each check turns one written conclusion into a measurable statement about the
sweep summaries and says whether the numbers bear it out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from coopnav.frames import FloatArray

Points = Sequence[Mapping[str, float]]

#: A trend counts as shown when the Spearman rank correlation of the metric
#: with the swept value is at least this (0.9: nearly monotone).
MONOTONE_RHO = 0.9
#: "Degrades near the baseline": the residual there is at least this many times
#: the best residual of the sweep.
DEGRADE_FACTOR = 2.0
#: "Beyond about four times the baseline length".
FAR_BASELINE_MULTIPLE = 4.0


@dataclass(frozen=True, slots=True)
class Verdict:
    """One conclusion and what the reproduction shows.

    Attributes:
        source: Where the thesis says it.
        claim: The conclusion, paraphrased.
        measure: The numbers it was judged by.
        shown: Whether the reproduction shows it.
    """

    source: str
    claim: str
    measure: str
    shown: bool


def _ranks(values: Sequence[float]) -> FloatArray:
    v = np.asarray(values, dtype=np.float64)
    order = np.argsort(v, kind="stable")
    ranks = np.empty(len(v))
    ranks[order] = np.arange(len(v), dtype=np.float64)
    for value in np.unique(v):  # tied values share their mean rank
        tied = v == value
        ranks[tied] = ranks[tied].mean()
    return ranks


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman rank correlation, ties given their mean rank.

    Args:
        x: First sequence.
        y: Second sequence, same length.

    Returns:
        The correlation in ``[-1, 1]``; 0 when either sequence is constant
        (a flat series shows no trend).
    """
    rx, ry = _ranks(x), _ranks(y)
    if np.ptp(rx) == 0.0 or np.ptp(ry) == 0.0:
        return 0.0
    return float(np.corrcoef(rx, ry)[0, 1])


def _series(points: Points, key: str) -> tuple[list[float], list[float]]:
    return [p["x"] for p in points], [p[key] for p in points]


def _trend(source: str, claim: str, points: Points, key: str = "residual_mean_m", sign: float = 1.0) -> Verdict:
    x, y = _series(points, key)
    rho = spearman(x, y)
    return Verdict(
        source,
        claim,
        f"Spearman rho of {key} with x = {rho:+.3f} ({y[0]:.2f} -> {y[-1]:.2f})",
        sign * rho >= MONOTONE_RHO,
    )


def judge(sweeps: Mapping[str, Points], single: Mapping[str, float], baseline_m: float) -> list[Verdict]:
    """Judge every conclusion.

    Args:
        sweeps: Summaries by sweep name (``transit-time``, ``baseline-length``,
            ``baseline-distance``, ``range-errors``).
        single: The single run's summary.
        baseline_m: The baseline length of the distance sweep.

    Returns:
        One verdict per conclusion.
    """
    out = [
        Verdict(
            "Ch. V.F", "The correction significantly reduces the relative error (single run, Figs. 53-56)",
            f"{single['pre_error_m']:.1f} m -> {single['residual_m']:.1f} m "
            f"({single['percent_reduction']:.1f} % reduction)",
            single["percent_reduction"] > 50.0,
        ),
        _trend("Ch. V.E.2, Fig. 47", "Very sensitive to DR error accumulated during the procedure: the residual "
               "grows with the time between TPs", sweeps["transit-time"]),
        _trend("Ch. V.E.3, Fig. 49", "Degrades as the baseline length increases", sweeps["baseline-length"]),
        _trend("Ch. V.E.5, Fig. 52", "Spurious ranges (p = 0.4) degrade the correction as their size grows",
               sweeps["range-errors"]),
    ]  # fmt: skip
    dist = sweeps["baseline-distance"]
    x, res = _series(dist, "residual_mean_m")
    best = int(np.argmin(res))
    far = [r for xi, r in zip(x, res, strict=True) if xi >= FAR_BASELINE_MULTIPLE * baseline_m]
    out.append(
        Verdict(
            "Ch. V.E.4, Fig. 51",
            "Degrades when the LV is close to the baseline",
            f"residual {res[0]:.2f} m at {x[0]:g} m vs best {res[best]:.2f} m at {x[best]:g} m",
            res[0] >= DEGRADE_FACTOR * res[best],
        )
    )
    out.append(
        Verdict(
            "Ch. V.E.4, Fig. 51",
            f"Begins to degrade again at about {FAR_BASELINE_MULTIPLE:g}x the baseline length",
            f"best at {x[best] / baseline_m:.1f}x the baseline; beyond {FAR_BASELINE_MULTIPLE:g}x it rises to "
            f"{max(far, default=float('nan')):.2f} m",
            bool(far) and x[best] < FAR_BASELINE_MULTIPLE * baseline_m and max(far) >= DEGRADE_FACTOR * res[best],
        )
    )
    out.append(
        _trend("Ch. V.E.4, Fig. 51", "The error without correction falls as the TPs move further behind the LV "
               "(an artifact of the FV starting at the origin)", dist, "pre_error_mean_m", sign=-1.0)
    )  # fmt: skip
    return out

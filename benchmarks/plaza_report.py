"""``coopnav bench plaza``'s report: the figure, ``plaza.md`` and the comparison with the committed numbers."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coopnav.io.tables import format_table

Results = dict[str, dict[str, dict[str, float]]]


def figure(extras: dict[str, Any]) -> Figure:
    """GT, DR and the best batch factor graph track of each dataset."""
    fig = Figure(figsize=(6 * len(extras), 5.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(extras)))
    for ax, (name, ex) in zip(axes, extras.items(), strict=True):
        # North up, east right: the chart coopnav's NED reading of the dataset draws.
        lines = (("GT", "truth", "black"), ("DR", "dr", "tab:red"), (f"FG {ex['best']}", "best_track", "tab:blue"))
        for label, key, color in lines:
            if ex[key] is not None:
                xy = np.asarray(ex[key])
                ax.plot(xy[:, 1], xy[:, 0], color=color, lw=0.8, label=label)
        beacons = np.array(list(ex["beacons"].values()))
        ax.plot(beacons[:, 1], beacons[:, 0], "k^", label="beacons")
        ax.set_aspect("equal")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.set_title(name)
        ax.legend(fontsize="small")
    return fig


def markdown(results: Results, extras: dict[str, Any]) -> str:
    """``plaza.md``: the table, the quirks handled and the tuning."""
    rows = [{"dataset": d, "estimator": e, **v} for d, per in results.items() for e, v in per.items()]
    lines = ["# CMU Plaza1 / Plaza2: DR, EKF and fleet factor graph against ground truth", "",
             "`coopnav bench plaza`. Position error against GT at every GT time, unaligned. `-bias`: a range bias "
             "per beacon; `-scale`: one range scale error for all beacons. Numbers in `plaza.json`. The graphs run "
             "as a user would run them: `coopnav convert plaza1 plaza1.pyfg`, then `coopnav smooth plaza1.pyfg "
             "--config fg-batch.toml` (the tuning below as the config, its noise held); DR and the EKF (the CLI has "
             "no fixed-beacon EKF view) take the loader's stream. `fg-batch-defaults` is `coopnav smooth plaza1.pyfg` "
             "with no settings at all: the default noise models calibrated on the log and, with the beacons as a "
             "length standard, a common range scale estimated (issue 12: within 10 % of the tuned best).", "",
             "```", format_table(rows).rstrip(), "```", ""]  # fmt: skip
    lines += _NOTES
    for name, ex in extras.items():
        lines += ["", f"## Quirks handled: {name}", ""]
        lines += [f"- {note}" for note in ex["quirks"].notes]
    return "\n".join(lines) + "\n"


_NOTES = [
    "## Range model: why a scale",
    "",
    "Against GT the ranges read long, +2.8 m median, per-beacon medians +1.9 to +3.7 m. The residual is not "
    "a constant: it grows with the range, residual = -0.02 m + 0.066 x range in both datasets, and a "
    "scale alone (+6.56 % Plaza1, +6.53 % Plaza2) leaves a 0.51 m sigma where a per-beacon bias leaves "
    "1.0-1.8 m (the loader reports both). So besides the per-beacon bias asked for, the graph and the EKF "
    "can estimate one range scale error (a radio time-base or propagation-speed calibration); nothing but "
    "the ranges and DR goes in, GT only scores. No built-in GTSAM factor has a multiplicative range "
    "unknown: the batch solves it with built-in range factors at the current scale and a Schur-complement "
    "step for the scale (`coopnav.estimators.graph.profile`); iSAM2 keeps a Python `CustomFactor`, which is "
    "why the `fg-isam2-scale` runs are the slowest.",
    "",
    "## Tuning",
    "",
    "- Odometry: 2 % of distance along track, 1 % across, heading walk 60 deg/sqrt(h). Plaza2's gyro "
    "drifts about 0.3 deg/s (2.2 rad over its 409 s, the whole of its 31 m DR error), which the heading walk "
    "must allow; 5 %/2.5 % was worse on both sets with a bias, 1 %/0.5 %/30 deg/sqrt(h) better on Plaza2 "
    "and worse on Plaza1. GTSAM's example uses (0.05 m, 0.01 m, 0.2 rad) per 0.1-0.2 s DR step, far looser.",
    "- Kernel: Huber at 1.345 sigma. No range is a gross outlier (none is more than 7 m off GT), so a "
    "redescending kernel (Tukey, and Cauchy in the tail) can only throw away good ranges; with a per-beacon "
    "bias Huber, Cauchy and no kernel were within 0.05 m of each other at 2 m sigma.",
    "- Range sigma: the residual spread each model leaves against GT: 3 m for plain ranges (which also "
    "carry the bias), 2 m with a bias, 0.5 m with a scale. A 1 m sigma with a bias was 0.05-0.6 m worse.",
    "- Bias prior: zero mean, 5 m; scale prior: zero mean, 0.1.",
    "- Incremental: iSAM2 updated every 25 ranges after a Levenberg-Marquardt batch over the first 150, as "
    "in GTSAM's example; batch is Levenberg-Marquardt over everything from iSAM2's solution.",
    "",
    "## Against the goal",
    "",
    "The goal was at most 1.0 m RMSE for the batch graph on both sets. A per-beacon bias cannot reach it on "
    "Plaza1: its ranges span 5-75 m, so a 6.5 % scale error varies by 4.5 m along one beacon's ranges and no "
    "constant absorbs it (1.11-1.27 m whatever the odometry, kernel or sigma in the grid tried). The range "
    "scale does, on both sets, and iSAM2 stays within 1 % of batch in every variant. Plain ranges make "
    "Plaza1 worse than its DR (whose 2 m error is already below the ranges' 2.8 m bias). Wall times are "
    "the whole `coopnav smooth` run on the exported PyFG file (reading it, the graph, the outputs).",
]


def compare(old: Results, new: Results) -> list[dict[str, object]]:
    """Each estimator's RMSE and max error beside the committed ones, and the RMSE's change (%).

    Args:
        old: The ``plaza.json`` being replaced (``{}`` if none).
        new: This run's results.

    Returns:
        One row per dataset and estimator (``-`` where the old file has none).
    """
    rows: list[dict[str, object]] = []
    for name, per in new.items():
        for est, got in per.items():
            was = old.get(name, {}).get(est)
            change = "-" if not was else f"{100.0 * (got['rmse_m'] / was['rmse_m'] - 1.0):+.2f}"
            rows.append({"dataset": name, "estimator": est, "old_rmse_m": was["rmse_m"] if was else "-",
                         "rmse_m": got["rmse_m"], "rmse_change_pct": change,
                         "old_max_m": was["max_m"] if was else "-", "max_m": got["max_m"]})  # fmt: skip
    return rows

"""``ftl.png``: the FTL bench's tracks and separations (:mod:`benchmarks.ftl_bench`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure


def figure(runs: dict[str, dict[str, Any]], estimators: Sequence[str]) -> Figure:
    """Tracks of the thesis runs (Figs. 65, 67) and separation over time for every run.

    Args:
        runs: :func:`benchmarks.ftl_bench.measure`'s runs, by name, each with its ``series``.
        estimators: The onboard estimators of the ``drift-<estimator>`` runs.

    Returns:
        The figure (not attached to pyplot).
    """
    fig = Figure(figsize=(15, 9), layout="constrained")
    axes = fig.subplots(2, 3)
    for ax, name in zip(axes[0], ("perfect-comms", "dead-zone-60s", "drift-fg-isam2"), strict=True):
        s = runs[name]["series"]
        ax.plot(s["lv_e"], s["lv_n"], lw=0.8, label="LV (true)")
        ax.plot(s["fv_e"], s["fv_n"], lw=0.8, label="FV (true)")
        ax.set_aspect("equal")
        ax.set_title(f"{name}: tracks")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.legend(fontsize="small")
    for ax, names in zip(axes[1], (("perfect-comms", "dead-zone-60s", "dead-zone-60s-loiter"),
                                   tuple(f"drift-{e}" for e in estimators)), strict=False):  # fmt: skip
        for name in names:
            s = runs[name]["series"]
            ax.plot(np.array(s["t"]) / 60.0, s["sep"], lw=0.7, label=name)
        ax.axhline(8.0, color="k", ls="--", lw=0.7, label="d_min")
        ax.set_yscale("log")
        ax.set_xlabel("time (min)")
        ax.set_ylabel("true separation (m)")
        ax.legend(fontsize="small")
    ax = axes[1][2]
    for est in estimators:
        s = runs[f"drift-{est}"]["series"]
        ax.plot(np.array(s["t"]) / 60.0, s["err"], lw=0.7, label=est)
    ax.set_yscale("log")
    ax.set_xlabel("time (min)")
    ax.set_ylabel("error of the FV's LV estimate (m)")
    ax.set_title("drift runs")
    ax.legend(fontsize="small")
    return fig

"""``speed.md``: :mod:`benchmarks.speed_bench`'s numbers as the page a reader reads."""

from __future__ import annotations

import math
from typing import Any

from benchmarks.speed_compare import (
    compare_markdown,
    compare_target_lines,
)
from benchmarks.speed_parts import TARGET_KEYFRAME_RMSE_RATIO, python_share
from benchmarks.speed_settings import BEFORE_FIX, WALK_FACTOR
from coopnav.estimators.parts import OdometryNoise
from coopnav.io.tables import format_table


def markdown(r: dict[str, Any]) -> str:
    """``speed.md`` from the numbers."""
    t = r["targets"]
    fl = r["fixed_lag"]
    key = r["keyframing"]
    lo_h, hi_h = fl["memory_hours"]

    def met(name: str) -> str:
        return "met" if t[name]["met"] else "**not met**"

    cols = ("hours", "poses", "wall_s", "build_s", "solve_s", "covariance_s", "peak_mb", "rmse_m", "aligned_rmse_m")
    batch_rows = [{**{k: b[k] for k in cols}, "python_share": python_share(b)} for b in r["batch"]]
    lat_rows = [{"estimator": n, **{k: r[n].get(k, math.nan) for k in ("p50_ms", "p99_ms", "max_ms")}}
                for n in ("isam2", "fixed_lag", "ekf", "closed_form")]  # fmt: skip
    env = r["environment"]
    lines = [
        "# Speed and memory on long missions", "",
        f"`coopnav bench speed`; numbers in `speed.json`. Synthetic two-vehicle logs ({r['logs']['generator']}), "
        f"DR at {r['logs']['dr_rate_hz']:g} Hz, a range every {r['logs']['range_every_s']:g} s. "
        f"Machine: {env['cpus']} cores ({env['machine']}), Python {env['python']}, GTSAM {env['gtsam']}, "
        f"numpy {env['numpy']}; load average at start {r['loadavg_start'][0]:.2f}, at end "
        f"{r['loadavg_end'][0]:.2f} (the cores are shared: above ~1 the wall times are inflated).", "",
        "## Targets", "",
        f"- 24 h two-vehicle batch <= {t['batch_24h_s']['target']:g} s: {t['batch_24h_s']['measured']:.1f} s "
        f"(the {t['batch_24h_s'].get('hours', 24.0):g} h log), "
        f"{met('batch_24h_s')}.",
        f"- fixed-lag p99 <= {t['fixed_lag_p99_ms']['target']:g} ms with memory flat: p99 "
        f"{fl['p99_ms']:.2f} ms; estimator memory {fl['estimator_mb_6h']:.1f} MB at {lo_h:g} h, "
        f"{fl['estimator_mb_24h']:.1f} MB at {hi_h:g} h ({'flat' if fl['memory_flat'] else 'not flat'}): "
        f"{met('fixed_lag_p99_ms')}.",
        f"- Python's share of the graph's time <= {t['python_share']['target']:.0%} (24 h batch): "
        f"{t['python_share']['measured']:.0%} (Python {r['python_vs_gtsam']:.0%} of the time inside GTSAM), "
        f"{met('python_share')}. Measured by the clock: the time inside GTSAM's calls (the final solve, the "
        "elimination and joint marginals of the covariance) against the wall time of building, solving and "
        "the covariance at every range, both without the checkpoint solves (GTSAM time the plain script does "
        "not spend: counted in the whole, extra solving would lower the share with no Python saved; with them "
        f"the share is {r['python_share_with_checkpoints']:.0%}); the rest is Python (DR bookkeeping, making "
        "the factors, the delayed start's search, mapping the covariances).",
        *compare_target_lines(r),
        f"- Keyframes cost <= {TARGET_KEYFRAME_RMSE_RATIO - 1:.0%} aligned RMSE against full-rate nodes: "
        f"ratio {key['rmse_ratio']:.3f}, {met('keyframe_rmse_ratio')}.", "",
        *compare_markdown(r["side_by_side"]),
        "## Batch (`fg-batch`) against mission length", "",
        "Each length in a fresh process: build (every `add`, including the checkpoint solves that place new "
        "nodes), solve (the final tight Levenberg-Marquardt and Gauss-Newton polish), covariance (the smoothed "
        "correction with its covariance at every range: one METIS elimination, then a joint marginal per range). "
        f"Growth exponent (log-log slope of wall time on poses): {r['batch_growth_exponent']:.2f}. Peak RSS "
        "includes the log's records, held in memory as `coopnav smooth` holds them (72 h: ~536 000 messages).", "",
        "```", format_table(batch_rows).rstrip(), "```", "",
        "`rmse_m` is the correction's raw error, `aligned_rmse_m` the same after the one SE(2) fit of both "
        "vehicles' smoothed positions onto their truth (what ranges cannot see left out, as the fleet bench's "
        "aligned score). The LV's origin is an unknown initial offset (`prior.offset_sigma_m`, 100 m), so the "
        "pair's common rotation about the FV's origin rests on the two compass priors alone and the raw error "
        "includes that rotation times the range; before the offset prior (34d1f50) the LV's origin was held to "
        "1 m, 500 m from the FV's, and held the rotation too.", "",
        "The RMSE grows with the mission: ranges between the two vehicles cannot see a common rotation of both "
        f"tracks, and the graph's heading random walk ({OdometryNoise().heading_walk_deg_per_sqrt_h:g} "
        "deg/sqrt(h)) lets that rotation wander over the hours, while these logs' compass biases are constant. "
        f"With a {WALK_FACTOR:g}x smaller walk ({r['heading_walk_check']['heading_walk_deg_per_sqrt_h']:g} "
        f"deg/sqrt(h)) the {r['heading_walk_check']['hours']:g} h RMSE is {r['heading_walk_check']['rmse_m']:.2f} m "
        f"instead of {r['heading_walk_check']['default_walk_rmse_m']:.2f} m (aligned "
        f"{r['heading_walk_check']['aligned_rmse_m']:.2f} m instead of "
        f"{r['heading_walk_check']['default_walk_aligned_rmse_m']:.2f} m): a modelling choice for real, slowly "
        "varying biases, not a solver problem.", "",
        f"## Per-update latency (a range's `add`, {r['logs']['latency_hours']:g} h mission)", "",
        "```", format_table(lat_rows).rstrip(), "```", "",
        f"Fixed-lag: lag {fl['lag_s']:g} s, `{fl['config']}` (the estimator keeps no record of its factors and "
        "forgets the DR samples, nodes and ranges from before the window). With the default "
        "`keep_history=True` it keeps every factor "
        "and DR sample for `graph()` and offline use: estimator memory "
        + ", ".join(f"{v:.1f} MB at {k.removeprefix('estimator_mb_')}" for k, v in fl["keep_history_default"].items())
        + f". Peak RSS of the whole process: {fl['peak_mb_6h']:.0f} MB at {lo_h:g} h, {fl['peak_mb_24h']:.0f} MB at "
        f"{hi_h:g} h (imports included; the log is generated an hour at a time and not kept).", "",
        "Where the Python time goes (cProfile of a 2 h log): mapping each range's covariance into its "
        "estimate (`relative_estimate`, the widening between ranges, `RelativeEstimate`'s checks), the "
        "per-message DR bookkeeping (`RelativeInputs.add`, one `DrPose` per sample) and the delayed start's "
        "global search, in that order. All are linear in the log, like the solves, so the share is about the "
        "same at every length: reaching 25 % takes DR arrays into the graph (a batch add) and a vectorised "
        "covariance mapping, not a local fix.", "",
        "## What was fixed", "",
        f"- Batch mode ran an iSAM2 update at every range before its one Levenberg-Marquardt; measured once before "
        f"the fix (same log sizes, load average 3-6): 6 h {BEFORE_FIX['6h_s']:g} s, 24 h {BEFORE_FIX['24h_s']:g} s "
        "(of it 548 s in the per-range iSAM2 updates). Now the graph is built with a few checkpoint solves "
        "(after each of the first 10 ranges, then each time the ranges double) and one final solve; the final "
        "Levenberg-Marquardt is polished by Gauss-Newton steps, since it stalls micrometres short of the minimum "
        "on these ill-conditioned graphs wherever it starts.",
        "- The batch covariance: one elimination in METIS order instead of `gtsam.Marginals` (COLAMD), whose deep "
        "Bayes tree made each joint marginal ~5x slower; node lookup by bisect instead of an array copy per query.",
        "- Fixed-lag memory: with `keep_history=False` the estimator keeps no copy of every factor (nor the unused "
        "initial values, dropped in every mode), and forgets DR samples, nodes and ranges older than the window. "
        "What still grows (~0.1 MB/h) is GTSAM's: its iSAM2 keeps an empty slot for every factor it ever held "
        "(measured: 23 001 slots for 124 live factors at 24 h).", "",
        "## Keyframing", "",
        f"{key['description'][0].upper()}{key['description'][1:]}. On the {key['hours']:g} h log: "
        f"{key['keyframe_poses']} poses, "
        f"aligned RMSE {key['keyframe_aligned_rmse_m']:.3f} m (raw {key['keyframe_rmse_m']:.3f} m); a node at every "
        f"DR sample ({key['full_rate_poses']} poses, same noise models and origin priors): aligned RMSE "
        f"{key['full_rate_aligned_rmse_m']:.3f} m (raw {key['full_rate_rmse_m']:.3f} m; ratio "
        f"{key['rmse_ratio']:.3f}). The odometry "
        "sigma grows linearly with distance, so fifteen 1 s increments are together more confident than one 15 s "
        "increment: the full-rate graph is the stiffer of the two.", "",
    ]  # fmt: skip
    return "\n".join(lines)

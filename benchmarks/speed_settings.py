"""``coopnav bench speed``'s settings: the missions' lengths, the issue's targets, the result files."""

from __future__ import annotations

from coopnav.estimators.protocol import Pair

PAIR = Pair(fv="fv", lv="lv")

RESULT_JSON = "speed.json"

RESULT_MD = "speed.md"

BATCH_HOURS: tuple[float, ...] = (1.0, 6.0, 24.0, 72.0)

LATENCY_HOURS = 6.0

MEMORY_HOURS: tuple[float, ...] = (6.0, 24.0)

#: The issue's targets on this 2-core machine.
TARGET_BATCH_24H_S = 30.0

TARGET_FIXED_LAG_P99_MS = 5.0

#: Python's share of the graph's time (outside GTSAM's calls, of the batch's wall time).
TARGET_PYTHON_SHARE = 0.25

#: The side-by-side logs (h): two vehicles, and the 5-vehicle fleet; the default length the bench scales.
COMPARE_HOURS = (24.0, 6.0)

#: Fixed-lag memory counts as flat if 4x the mission grows the estimator's share by less than this.
FLAT_MEMORY_MB = 5.0

#: fg-batch before the fix (iSAM2 update at every range, then LM), measured once on this machine (load 3-6).
BEFORE_FIX = {"6h_s": 4.4, "24h_s": 563.0}

#: The RMSE-growth check shrinks the graph's heading random walk by this factor.
WALK_FACTOR = 10.0

#: What each batch row of speed.json holds.
BATCH_KEYS = ("hours", "poses", "wall_s", "peak_mb", "rmse_m", "aligned_rmse_m", "build_s", "solve_s",
              "covariance_s", "gtsam_s", "checkpoint_s", "python_s", "python_share")  # fmt: skip

#: The mission length ``--hours`` replaces: every log scales by ``--hours / REFERENCE_HOURS``.
REFERENCE_HOURS = 24.0

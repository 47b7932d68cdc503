"""Tests for benchmarks.kernels_bench: every kernel stays on the right branch of a clean simulator log."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import kernels_bench


@pytest.mark.parametrize("seed", [0, 7])
def test_no_kernel_costs_more_than_its_efficiency_on_clean_ranges(seed: int) -> None:
    """Seed 7 once left Cauchy 20 m off and seed 0 Tukey 511 m off (no kernel: 1.8 and 1.7 m).

    The cause was the batch's own state, not the kernels: a branch check compared a placement
    with nodes still at dead reckoning since the last checkpoint, and Tukey's zero weight beyond
    its width left such nodes where they were. A 95 %-efficiency kernel's RMSE on Gaussian ranges
    is ``1 / sqrt(0.95)`` = 1.03 times the least squares'; a wrong branch costs tens of metres.
    Twice the least squares' RMSE separates the two with room for one seed's luck.
    """
    errors = kernels_bench.seed_errors((False, seed, None))
    rmse = {k: float(np.sqrt(np.mean(np.square(e)))) for k, e in errors.items()}
    for kernel in ("huber", "cauchy", "tukey"):
        assert rmse[kernel] < 2.0 * rmse["none"], rmse

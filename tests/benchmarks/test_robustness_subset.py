"""Tests for benchmarks.robustness_subset: the summary of a few cases."""

from __future__ import annotations

from benchmarks import robustness_subset
from benchmarks.robustness_subset import Row


def test_the_summary_gives_medians_and_the_mean_nees_with_its_interval() -> None:
    rows = {("turning", "fg-isam2"): [Row("turning", f, 2.0 * f, n, 0.9, 7.6, 1.0, "ok")
                                      for f, n in ((0.5, 1.0), (1.5, 3.0), (9.0, 2.0))]}  # fmt: skip
    (line,) = robustness_subset.summary(rows)
    # Median final 1.5, median RMSE 3.0, mean NEES 2.0; the mean of 3 chi-square(2) draws, times 3,
    # is chi-square(6): its 2.5 % and 97.5 % points over 3 are 0.41 and 4.82.
    assert "n=3 final_med    1.50 rmse_med    3.00 nees_mean    2.00 [0.41, 4.82]" in line
    assert line.endswith("wall 3 s")


def test_no_arguments_prints_the_usage() -> None:
    assert robustness_subset.main([]) == 2

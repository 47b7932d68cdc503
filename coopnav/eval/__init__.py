"""Scoring estimates against ground truth: one truth per log, one set of statistics, three variants.

Every score in coopnav (the log pipelines, the CLI, the benchmarks) comes from
here, so one number means one thing everywhere:

* :class:`Truth` holds each vehicle's ground-truth track and DR track, read
  from a log's :class:`~coopnav.messages.GroundTruth` and
  :class:`~coopnav.messages.NavSample` records in one pass.
* :class:`ErrorStats` is the one fixed set of statistics of an error series,
  evo's APE set plus the final error: RMSE, mean, median, standard deviation
  (population), min, max, final, and the count. An empty series has no
  statistics (:func:`error_stats` gives ``None``), never NaNs.
* A sample is scored only where truth exists: inside the time span of every
  track its reference needs. Truth is never held past its ends; the samples
  outside are left out and counted (:attr:`Score.unscored`).

The variants: a vehicle's position, raw (:meth:`Truth.position`) or after the
one SE(2) transform of all the estimates that best fits the truth
(:func:`score_aligned`, the gauge ranges cannot see); and a pair's relative
quantities, the LV-minus-FV position (:meth:`Truth.relative`) and the
correction ``(LV true - LV DR) - (FV true - FV DR)`` the relative estimators
estimate (:meth:`Truth.correction`).

Three modules: :mod:`~coopnav.eval.stats` (the statistics), :mod:`~coopnav.eval.truth`
(the truth and its references) and :mod:`~coopnav.eval.scores` (scoring); every name is
re-exported here.
"""

from coopnav.consistency import nees
from coopnav.eval.scores import Score, score, score_aligned, score_position
from coopnav.eval.stats import ErrorStats, distances, error_stats
from coopnav.eval.truth import Reference, Truth

# nees lives with the other consistency numbers (coopnav.consistency); it is exported here too
# because callers score with it beside the error statistics.
__all__ = ["ErrorStats", "Reference", "Score", "Truth", "distances", "error_stats", "nees", "score",
           "score_aligned", "score_position"]  # fmt: skip

"""The tracks a log replay gives: the LV in the FV's DR frame at every FV DR sample, with the correction's covariance.

The FV's DR is the frame, so its track is its DR, exactly. The LV's is its DR
plus the correction ``c`` then, and its covariance is ``c``'s (the LV's own DR is
known in its frame). Between ranges a smoothed correction is interpolated (its
covariance too, entry by entry, which keeps it positive semi-definite); a
filtered one is held from each range to the next (what the FV had), zero with
the drift prior's covariance before the first.

The tracks run to the FV's last DR sample, not to the last range: after it the
correction is held and the LV's track is its DR plus it, propagated with DR.
No range constrains it there, so its covariance grows: each vehicle's DR error
gains what the drift prior allows over its displacement since the last range
(:func:`~coopnav.estimators.inputs.drift_variance`), added to the last range's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from coopnav.estimators.inputs import RelativeInputs, drift_variance, prior_estimate
from coopnav.estimators.track import DrPose
from coopnav.frames import FloatArray
from coopnav.messages import RelativeEstimate
from coopnav.models.drift import DriftPrior
from coopnav.trajectory import Trajectory


def _covariances(estimates: Sequence[RelativeEstimate]) -> FloatArray:
    """``(n, 3)`` the estimates' ``(nn, ne, ee)`` covariance entries."""
    return np.array([(e.covariance[0], e.covariance[1], e.covariance[3]) for e in estimates]).reshape(-1, 3)


def _growth(
    inputs: RelativeInputs, prior: DriftPrior, since: float, grid: FloatArray, poses: Sequence[Sequence[DrPose]]
) -> FloatArray:
    """``(n,)`` the variance both vehicles' DR errors gain from ``since`` to each time (0 up to ``since``).

    ``poses`` holds the LV's and the FV's DR at each time of ``grid``.
    """
    out = np.zeros(grid.size)
    starts = (inputs.lv.at(since), inputs.fv.at(since))
    for k in np.flatnonzero(grid > since):
        for track, start in zip(poses, starts, strict=True):
            here = track[int(k)]
            out[k] += drift_variance(prior, math.hypot(here.north - start.north, here.east - start.east))
    return out


def replay_tracks(
    inputs: RelativeInputs, estimates: Sequence[RelativeEstimate], prior: DriftPrior, *, smoothed: bool
) -> tuple[Trajectory, Trajectory]:
    """Both tracks at every FV DR sample of the log (see the module docstring).

    Args:
        inputs: The whole log's view of the pair (DR of both, ranges).
        estimates: The correction at every range used, in time order (at least one).
        prior: The estimator's drift prior, for the covariance before the first range
            (filtered) and after the last.
        smoothed: Whether the estimates are smoothed (interpolated) or filtered (held).

    Returns:
        The LV's track (with the correction's covariance) and the FV's DR, on one time grid.
    """
    times = np.array([e.t for e in estimates])
    grid = np.array([p.t for p in inputs.fv.poses])
    c = np.array([(e.offset_north, e.offset_east) for e in estimates])
    cov = _covariances(estimates)
    if smoothed:  # np.interp holds the end values outside the ranges' span
        cn, ce = np.interp(grid, times, c[:, 0]), np.interp(grid, times, c[:, 1])
        entries = np.column_stack([np.interp(grid, times, cov[:, k]) for k in range(3)])
    else:
        i = np.searchsorted(times, grid, side="right") - 1
        cn, ce = (np.where(i >= 0, c[np.maximum(i, 0), k], 0.0) for k in (0, 1))
        entries = cov[np.maximum(i, 0)]
        for k in np.flatnonzero(i < 0):  # before the first range the correction is the prior's zero
            entries[k] = _covariances([prior_estimate(inputs, prior, float(grid[k]))])[0]
    lv = [inputs.lv.at(float(t)) for t in grid]
    fv = [inputs.fv.at(float(t)) for t in grid]
    grown = _growth(inputs, prior, float(times[-1]), grid, (lv, fv))
    entries[:, 0] += grown
    entries[:, 2] += grown
    matrices = np.stack([entries[:, 0], entries[:, 1], entries[:, 1], entries[:, 2]], axis=1).reshape(-1, 2, 2)
    lv_track = Trajectory(inputs.pair.lv, grid, np.array([p.north for p in lv]) + cn,
                          np.array([p.east for p in lv]) + ce, np.array([p.heading for p in lv]),
                          matrices)  # fmt: skip
    fv_track = Trajectory(inputs.pair.fv, grid, np.array([p.north for p in fv]), np.array([p.east for p in fv]),
                          np.array([p.heading for p in fv]))  # fmt: skip
    return lv_track, fv_track

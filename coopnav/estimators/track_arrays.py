"""A DR track's poses at many times at once: :meth:`DrTrack.at <coopnav.estimators.track.DrTrack.at>` in numpy.

Smoothing a whole log asks for every vehicle's DR at each of its own samples
(the smoothed track is the keyframes carried by the DR increments), tens of
thousands of times a vehicle; one Python call of ``DrTrack.at`` each was a
tenth of the fleet view's graph time. Inside the track, between two plain DR
samples, the interpolation is the same arithmetic on arrays, so it gives the
same floats; the few times ``DrTrack.at`` treats otherwise (before the first
sample, after the last, after a status report's plan) are asked of it one by
one, so the rule stays in one place.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from coopnav.estimators.track import DrTrack
from coopnav.frames import FloatArray, wrap_angle


def dr_at(track: DrTrack, times: ArrayLike) -> FloatArray:
    """``(north, east, heading)`` of ``track.at(t)`` for every time, as one ``(n, 3)`` array.

    Args:
        track: A DR track (not empty).
        times: Times (s), any order.

    Returns:
        One row per time, equal to ``track.at``'s pose.

    Raises:
        ValueError: If the track is empty.
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    poses = track.poses
    if not poses:
        raise ValueError(f"{track.vehicle}: no DR samples yet")
    at = np.array([(p.t, p.north, p.east, p.heading) for p in poses], dtype=np.float64)
    planned = np.array([bool(p.route) for p in poses])
    i = np.searchsorted(at[:, 0], t, side="right")
    # Strictly inside the samples, after a sample without a plan: linear, as DrTrack.at.
    inside = (i > 0) & (i < len(poses))
    inside[inside] = ~planned[i[inside] - 1]
    p0, p1 = at[i[inside] - 1], at[i[inside]]
    w = (t[inside] - p0[:, 0]) / (p1[:, 0] - p0[:, 0])
    out = np.empty((t.size, 3), dtype=np.float64)
    out[inside, 0] = p0[:, 1] + w * (p1[:, 1] - p0[:, 1])
    out[inside, 1] = p0[:, 2] + w * (p1[:, 2] - p0[:, 2])
    out[inside, 2] = wrap_angle(p0[:, 3] + w * wrap_angle(p1[:, 3] - p0[:, 3]))
    for j in np.flatnonzero(~inside).tolist():
        p = track.at(float(t[j]))
        out[j] = (p.north, p.east, p.heading)
    return out

"""Paths the synthetic logs' vehicles fly: a lawnmower over a square, and positions along a closed polyline."""

from __future__ import annotations

import numpy as np

from coopnav.frames import FloatArray


def raster(area_m: float, spacing_m: float, along_north: bool) -> FloatArray:
    """Waypoints of a lawnmower over a square, flown there and back (a closed loop).

    Args:
        area_m: Side of the square (its south-west corner at the origin).
        spacing_m: Distance between legs.
        along_north: Legs run north-south (else east-west).

    Returns:
        ``(k, 2)`` waypoints (north, east), first and last equal.
    """
    legs = int(area_m // spacing_m) + 1
    points: list[tuple[float, float]] = []
    for j in range(legs):
        across = j * spacing_m
        ends = (0.0, area_m) if j % 2 == 0 else (area_m, 0.0)
        points.extend((a, across) if along_north else (across, a) for a in ends)
    there = np.array(points, dtype=np.float64)
    return np.concatenate([there, there[-2::-1]])


def along_path(waypoints: FloatArray, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Positions and headings at arc lengths ``s`` along a closed polyline, repeated as needed.

    Args:
        waypoints: ``(k, 2)`` polyline whose last point is its first.
        s: Arc lengths (m, >= 0).

    Returns:
        ``(n, 2)`` positions and ``(n,)`` headings (rad, the leg's bearing).
    """
    seg = np.diff(waypoints, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    keep = seg_len > 0.0  # the turn-back point repeats a waypoint
    starts, seg, seg_len = waypoints[:-1][keep], seg[keep], seg_len[keep]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    u = np.mod(s, cum[-1])
    k = np.clip(np.searchsorted(cum, u, side="right") - 1, 0, len(seg_len) - 1)
    frac = (u - cum[k]) / seg_len[k]
    pos = starts[k] + frac[:, None] * seg[k]
    return pos, np.arctan2(seg[k, 1], seg[k, 0])

"""The ranges a Cramer-Rao bound is computed over, in DR terms (:class:`RangeGeometry`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopnav.errors import ConfigError
from coopnav.frames import ArrayLike, FloatArray
from coopnav.models.drift import drift_matrix

N_THETA = 4
"""Drift parameters ``(a_L, b_L, a_F, b_F)``."""

N_C = 2
"""The correction ``c = (north, east)``."""


@dataclass(frozen=True, slots=True, eq=False)
class RangeGeometry:
    """Where the ``K`` ranges were taken, in DR terms: all a bound needs besides ``theta``.

    Arrays are copied and made read-only. ``eq=False``: arrays have no single
    truth value, so instances compare (and hash) by identity.

    Attributes:
        t: Range times (s), shape ``(K,)``.
        d: FV minus LV DR position at each range (m), ``(K, 2)``.
        m: Drift matrices there (:func:`~coopnav.models.drift.drift_matrix`), ``(K, 2, 4)``.
        dz: FV minus LV depth (m), ``(K,)``.
        sigma: One-sigma range noise (m, > 0), ``(K,)``.
    """

    t: FloatArray
    d: FloatArray
    m: FloatArray
    dz: FloatArray
    sigma: FloatArray

    def __post_init__(self) -> None:
        k = np.asarray(self.t).reshape(-1).shape[0]
        shapes = {"t": (k,), "d": (k, 2), "m": (k, N_C, N_THETA), "dz": (k,), "sigma": (k,)}
        for name, shape in shapes.items():
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != shape:
                raise ConfigError(f"RangeGeometry.{name} has shape {arr.shape}; expected {shape} for {k} ranges")
            if not np.all(np.isfinite(arr)):
                raise ConfigError(f"RangeGeometry.{name} holds non-finite values; drop or repair those ranges")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(self.sigma <= 0.0):
            raise ConfigError(f"RangeGeometry.sigma min {float(np.min(self.sigma))!r} m; every sigma must be > 0")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def subset(self, index: slice | ArrayLike) -> RangeGeometry:
        """The geometry of some of the ranges.

        Args:
            index: Anything that indexes the first axis (slice, mask, integers).

        Returns:
            A new geometry.
        """
        idx = index if isinstance(index, slice) else np.asarray(index)
        return RangeGeometry(self.t[idx], self.d[idx], self.m[idx], self.dz[idx], self.sigma[idx])


def geometry_from_tracks(
    t: ArrayLike,
    fv_dr: ArrayLike,
    lv_dr: ArrayLike,
    fv_origin: ArrayLike,
    lv_origin: ArrayLike,
    dz: ArrayLike,
    sigma: ArrayLike,
) -> RangeGeometry:
    """Build the geometry from both vehicles' DR positions at the range times.

    Args:
        t: Range times (s), ``(K,)``.
        fv_dr: The FV's DR ``(north, east)`` at those times, ``(K, 2)``.
        lv_dr: The LV's, ``(K, 2)``.
        fv_origin: The FV's DR origin, ``(2,)``.
        lv_origin: The LV's DR origin, ``(2,)``.
        dz: FV minus LV depth, scalar or ``(K,)``.
        sigma: Range sigmas, scalar or ``(K,)``.

    Returns:
        The geometry.
    """
    tt = np.asarray(t, dtype=np.float64).reshape(-1)
    fv = np.asarray(fv_dr, dtype=np.float64).reshape(-1, 2)
    lv = np.asarray(lv_dr, dtype=np.float64).reshape(-1, 2)
    m = drift_matrix(lv - np.asarray(lv_origin, dtype=np.float64), fv - np.asarray(fv_origin, dtype=np.float64))
    k = tt.shape[0]
    return RangeGeometry(tt, fv - lv, m, np.broadcast_to(dz, (k,)), np.broadcast_to(sigma, (k,)))

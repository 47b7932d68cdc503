"""A linearised graph as scipy arrays, and back: the whitened Jacobian, key columns, bulk positions.

GTSAM's ``sparseJacobian_`` numbers the columns by sorted key, each key taking its
dimension (a ``Pose2`` three, a ``Point2`` two, a ``double`` one), and the rows by
factor, in the graph's order; the last column is ``b``. The profile solver
(:mod:`coopnav.estimators.graph.profile`) and the calibration
(:mod:`coopnav.estimators.graph.calibrate.redundancy`) both read it here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gtsam
import numpy as np
import scipy.sparse

from coopnav.frames import FloatArray

_POSE_DIM, _POINT_DIM = 3, 2


def sparse_jacobian(
    linear: gtsam.GaussianFactorGraph, values: gtsam.Values, dims: Sequence[int]
) -> tuple[Any, FloatArray, list[int]]:
    """A linearised graph's whitened ``A`` (sparse CSR, m x n), ``b`` and each factor's first row.

    Args:
        linear: The linearised graph.
        values: The values it was linearised at (every key a column).
        dims: Each factor's rows.

    Returns:
        ``(A, b, starts)``.
    """
    starts = np.concatenate([[0], np.cumsum(dims)]).astype(int)
    m, n = int(starts[-1]), int(values.dim())
    triplets = np.asarray(linear.sparseJacobian_())
    rows, cols, vals = triplets[0].astype(int) - 1, triplets[1].astype(int) - 1, triplets[2]
    in_a = cols < n
    a = scipy.sparse.csr_matrix((vals[in_a], (rows[in_a], cols[in_a])), shape=(m, n))
    b = np.zeros(m)
    np.add.at(b, rows[~in_a], vals[~in_a])
    return a, b, starts.tolist()


def key_columns(values: gtsam.Values) -> list[tuple[int, int, int]]:
    """Each key's columns in :func:`sparse_jacobian`'s ``A``: ``(key, first column, dimension)``."""
    dims = values.dims()
    out, start = [], 0
    for key in np.sort(np.asarray(values.keys(), dtype=np.uint64)).tolist():
        d = int(dims[key])
        out.append((key, start, d))
        start += d
    return out


def vector_values(columns: Sequence[tuple[int, int, int]], delta: FloatArray) -> gtsam.VectorValues:
    """A step over :func:`key_columns` as GTSAM's ``VectorValues`` (to retract values by)."""
    out = gtsam.VectorValues()
    for key, start, d in columns:
        out.insert(key, np.asarray(delta[start : start + d]))
    return out


def positions(values: gtsam.Values) -> tuple[Any, FloatArray]:
    """Every pose's and point's key (sorted) and horizontal position, in bulk (no ``double`` values)."""
    keys = np.sort(np.asarray(values.keys(), dtype=np.uint64))
    dims = values.dims()
    dim = np.array([dims[k] for k in keys.tolist()])
    xy = np.zeros((keys.size, 2))
    # GTSAM's extractors walk the values in key order, as ``keys`` is.
    xy[dim == _POSE_DIM] = np.asarray(gtsam.utilities.extractPose2(values)).reshape(-1, 3)[:, :2]
    xy[dim == _POINT_DIM] = np.asarray(gtsam.utilities.extractPoint2(values)).reshape(-1, 2)
    return keys, xy

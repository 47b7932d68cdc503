"""Tests for coopnav.correction.result: the Correction record."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from coopnav.correction import Correction
from coopnav.correction.result import cov_tuple
from coopnav.errors import GeometryError, MessageError
from coopnav.messages import RelativeEstimate


def make(**changes: object) -> Correction:
    """A valid two-point correction, with ``changes`` applied."""
    base = Correction(
        north=3.0,
        east=-4.0,
        method="two-point",
        consistent=True,
        range_gap_m=0.0,
        residual_rms_m=0.0,
        covariance=(2.0, 0.5, 0.5, 1.0),
        alternative=(-150.0, -4.0),
    )
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]


def test_vector() -> None:
    c = make()
    np.testing.assert_array_equal(c.vector, [3.0, -4.0])
    assert c.vector.dtype == np.float64
    assert c.iterations == 0
    assert c.observability is None


def test_cov_is_the_row_major_matrix() -> None:
    c = make(covariance=(2.0, 0.5, 0.25, 1.0))
    np.testing.assert_array_equal(c.cov, [[2.0, 0.5], [0.25, 1.0]])
    assert c.cov.dtype == np.float64


def test_as_estimate_carries_offset_and_covariance() -> None:
    est = make().as_estimate(42.0)
    assert isinstance(est, RelativeEstimate)
    assert est.t == 42.0
    assert (est.offset_north, est.offset_east) == (3.0, -4.0)
    np.testing.assert_array_equal(est.cov, [[2.0, 0.5], [0.5, 1.0]])


def test_as_estimate_rejects_unbounded_covariance() -> None:
    with pytest.raises(GeometryError, match=r"two-point correction \(3\.000, -4\.000\) has an unbounded covariance"):
        make(covariance=(math.inf, math.inf, math.inf, math.inf)).as_estimate(0.0)


def test_as_estimate_validates_like_any_record() -> None:
    with pytest.raises(MessageError, match=r"RelativeEstimate\.t=nan is not finite"):
        make().as_estimate(math.nan)
    with pytest.raises(MessageError, match="not symmetric positive semi-definite"):
        make(covariance=(1.0, 2.0, 2.0, 1.0)).as_estimate(0.0)


def test_correction_is_frozen() -> None:
    c = make()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.north = 1.0  # type: ignore[misc]


def test_cov_tuple_is_row_major() -> None:
    cov = np.array([[1.0, 2.0], [3.0, 4.0]])
    out = cov_tuple(cov)
    assert out == (1.0, 2.0, 3.0, 4.0)
    assert all(type(v) is float for v in out)
    np.testing.assert_array_equal(np.reshape(out, (2, 2)), cov)

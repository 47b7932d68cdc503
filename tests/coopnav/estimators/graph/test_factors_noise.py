"""Tests for coopnav.estimators.graph.factors.range_noise: one shared model per sigma and kernel."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from coopnav.estimators.graph.factors import range_noise
from coopnav.estimators.parts import RobustKernel

CAUCHY, PLAIN = RobustKernel(), RobustKernel(kind="none")


def test_the_same_sigma_and_kernel_share_one_model() -> None:
    assert range_noise(0.5, CAUCHY) is range_noise(0.5, RobustKernel())
    assert range_noise(0.5, CAUCHY) is not range_noise(0.25, CAUCHY)
    assert range_noise(0.5, CAUCHY) is not range_noise(0.5, PLAIN)


@pytest.mark.parametrize("sigma", [0.25, 0.5])
def test_a_shared_model_whitens_by_its_own_sigma(sigma: float) -> None:
    # A range 1 m long measured as 0: the whitened error is 1 / sigma, whichever factor made the model first.
    plain = range_noise(sigma, PLAIN)
    assert isinstance(plain, gtsam.noiseModel.Isotropic)
    assert plain.whiten(np.array([1.0]))[0] == pytest.approx(1.0 / sigma, rel=1e-15)
    robust = range_noise(sigma, CAUCHY)
    assert isinstance(robust, gtsam.noiseModel.Robust)
    factor = gtsam.RangeFactorPose2(1, 2, 0.0, robust)
    values = gtsam.Values()
    values.insert(1, gtsam.Pose2())
    values.insert(2, gtsam.Pose2(1.0, 0.0, 0.0))
    # Cauchy's loss of the whitened error u: k^2 / 2 * log(1 + (u / k)^2).
    u, k = 1.0 / sigma, CAUCHY.k
    assert factor.error(values) == pytest.approx(k**2 / 2 * np.log1p((u / k) ** 2), rel=1e-12)

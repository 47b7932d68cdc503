"""Tests for coopnav.estimators.registry: every name builds a fresh, default estimator of the right kind."""

from __future__ import annotations

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators.base import Pair, RelativeEstimator
from coopnav.estimators.closed_form import ClosedFormConfig, ClosedFormEstimator
from coopnav.estimators.ekf import EkfConfig, EkfEstimator
from coopnav.estimators.factor_graph import FactorGraphEstimator
from coopnav.estimators.graph_parts import FactorGraphConfig, Mode
from coopnav.estimators.registry import ESTIMATOR_NAMES, make_estimator
from coopnav.messages import NavSample, RangeMeasurement

PAIR = Pair(fv="auv2", lv="auv1")
FG_MODES: dict[str, Mode] = {"fg-batch": "batch", "fg-isam2": "isam2", "fg-fixed-lag": "fixed-lag"}


def test_the_names() -> None:
    assert ESTIMATOR_NAMES == ("closed-form", "ekf", "fg-batch", "fg-isam2", "fg-fixed-lag")


@pytest.mark.parametrize("name", ESTIMATOR_NAMES)
def test_every_name_builds_for_the_pair(name: str) -> None:
    est = make_estimator(name, PAIR)
    assert est.inputs.pair == PAIR
    assert est.inputs.processed == []
    if name == "closed-form":
        assert isinstance(est, ClosedFormEstimator)
        assert est.config == ClosedFormConfig(pair=PAIR)
    elif name == "ekf":
        assert isinstance(est, EkfEstimator)
        assert est.config == EkfConfig(pair=PAIR)
        assert est.config.model == "drift"
    else:
        assert isinstance(est, FactorGraphEstimator)
        assert est.config == FactorGraphConfig(pair=PAIR, mode=FG_MODES[name])
        assert est.config.mode == FG_MODES[name]


@pytest.mark.parametrize("name", ESTIMATOR_NAMES)
def test_every_estimator_takes_a_stream(name: str) -> None:
    est: RelativeEstimator = make_estimator(name, PAIR)
    for t in range(0, 31):
        est.add(NavSample(float(t), "auv1", 0.0, 1.5 * t, 10.0, 1.5708, 1.5))
        est.add(NavSample(float(t), "auv2", -50.0, 1.5 * t, 20.0, 1.5708, 1.5))
    est.add(RangeMeasurement(30.0, "auv2", "auv1", 51.0, 1.0))
    assert len(est.inputs.processed) == 1
    e = est.estimate(30.0)
    assert e.t == 30.0
    assert e.covariance[1] == e.covariance[2]  # symmetric


def test_every_call_is_a_fresh_estimator() -> None:
    for name in ESTIMATOR_NAMES:
        a, b = make_estimator(name, PAIR), make_estimator(name, PAIR)
        assert a is not b
        assert a.inputs is not b.inputs


def test_unknown_name_lists_the_choices() -> None:
    with pytest.raises(ConfigError, match=r"^estimator 'fg' is unknown; choose from closed-form, ekf, fg-batch, "
                                          r"fg-isam2, fg-fixed-lag$"):  # fmt: skip
        make_estimator("fg", PAIR)
    with pytest.raises(ValueError, match="unknown"):  # a ConfigError is a ValueError too
        make_estimator("", PAIR)

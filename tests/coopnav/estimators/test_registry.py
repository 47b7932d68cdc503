"""Tests for coopnav.estimators.registry: every name builds a fresh, default estimator of the right kind."""

from __future__ import annotations

import dataclasses

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.parts import Mode, SolverConfig
from coopnav.estimators.protocol import Estimator, Pair
from coopnav.estimators.registry import make_estimator
from coopnav.messages import NavSample, RangeMeasurement

PAIR = Pair(fv="auv2", lv="auv1")
FG_MODES: dict[str, Mode] = {"fg-batch": "batch", "fg-isam2": "isam2", "fg-fixed-lag": "fixed-lag"}


def test_the_names() -> None:
    assert registry.names() == ("closed-form", "ekf", "fg-batch", "fg-isam2", "fg-fixed-lag")


@pytest.mark.parametrize("name", registry.names())
def test_every_name_builds_its_default_config(name: str) -> None:
    spec = registry.spec(name)
    config = spec.default_config(PAIR)
    assert config.pair == PAIR
    assert all(getattr(config.solver, path.split(".")[1]) == v for path, v in spec.fixed.items())
    if name in FG_MODES:
        assert config == GraphConfig(pair=PAIR, solver=SolverConfig(mode=FG_MODES[name]))
    assert spec.make(PAIR).smoothed is (name == "fg-batch")


def test_a_config_keeps_its_settings_but_the_name_fixes_its_own() -> None:
    est = make_estimator("fg-isam2", PAIR, GraphConfig(solver=SolverConfig(mode="batch", lag_s=30.0)))
    assert est.smoothed is False  # the name says isam2
    with pytest.raises(ConfigError, match=r"^estimator 'ekf' takes a EkfConfig, got a GraphConfig$"):
        make_estimator("ekf", PAIR, GraphConfig())


@pytest.mark.parametrize("name", registry.names())
def test_every_estimator_takes_a_stream(name: str) -> None:
    est: Estimator = make_estimator(name, PAIR)
    for t in range(0, 31):
        assert est.add(NavSample(float(t), "auv1", 0.0, 1.5 * t, 10.0, 1.5708, 1.5))
        assert est.add(NavSample(float(t), "auv2", -50.0, 1.5 * t, 20.0, 1.5708, 1.5))
    assert not est.add(NavSample(0.0, "other", 0.0, 0.0, 0.0, 0.0, 0.0))
    assert est.ranges_used == 0
    assert est.add(RangeMeasurement(30.0, "auv2", "auv1", 51.0, 1.0))
    # One range makes no two-point fix (the closed form) and no placement (the EKF waits for
    # init.min_ranges before its global start): those have used none yet.
    assert est.ranges_used == (0 if name in ("closed-form", "ekf") else 1)
    est.finalize()
    e = est.estimate(30.0)
    assert e.t == 30.0
    assert e.covariance[1] == e.covariance[2]  # symmetric


def test_every_call_is_a_fresh_estimator() -> None:
    for name in registry.names():
        a, b = make_estimator(name, PAIR), make_estimator(name, PAIR)
        a.add(NavSample(0.0, "auv1", 0.0, 0.0, 0.0, 0.0, 0.0))
        a.add(NavSample(0.0, "auv2", 0.0, 0.0, 0.0, 0.0, 0.0))
        a.add(RangeMeasurement(0.0, "auv2", "auv1", 1.0, 1.0))
        assert a is not b
        assert b.ranges_used == 0


def test_register_refuses_a_taken_or_reserved_name() -> None:
    spec = registry.spec("ekf")
    for name in ("ekf", "all", ""):
        with pytest.raises(ConfigError, match="empty, reserved or taken; choose another"):
            registry.register(dataclasses.replace(spec, name=name))


def test_unknown_name_lists_the_choices() -> None:
    with pytest.raises(ConfigError, match=r"^estimator 'fg' is unknown; choose from closed-form, ekf, fg-batch, "
                                          r"fg-isam2, fg-fixed-lag$"):  # fmt: skip
        make_estimator("fg", PAIR)
    with pytest.raises(ValueError, match="unknown"):  # a ConfigError is a ValueError too
        make_estimator("", PAIR)

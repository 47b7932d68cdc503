"""Tests for coopnav.estimators.graph.config: the calibrated fields."""

from __future__ import annotations

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.parts import OdometryNoise


def test_the_config_refuses_bad_calibrated_values() -> None:
    with pytest.raises(ConfigError, match=r"range_sigma_by_link\['lv~fv'\]: name the link 'fv~lv'"):
        GraphConfig(range_sigma_by_link={"lv~fv": 1.0})
    with pytest.raises(ConfigError, match=r"odometry_scale\['lv'\]=0.9 is outside"):
        GraphConfig(odometry_scale={"lv": 0.9})
    with pytest.raises(ConfigError, match="calibrate='on'"):
        GraphConfig(calibrate="on")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="range_sigma_by_link"):
        GraphConfig(range_sigma_by_link={"fv~lv": -1.0})


def test_the_config_picks_each_vehicles_noise_scale_and_link_sigma() -> None:
    noisy = OdometryNoise(0.02, 0.01, 10.0)
    cfg = GraphConfig(odometry_by_vehicle={"lv": noisy}, odometry_scale={"lv": 0.05},
                      range_sigma_by_link={"fv~lv": 0.1})  # fmt: skip
    assert (cfg.odometry_of("lv"), cfg.odometry_of("fv")) == (noisy, OdometryNoise())
    assert (cfg.scale_of("lv"), cfg.scale_of("fv")) == (0.05, 0.0)
    assert cfg.range_sigma(("lv", "fv"), 0.5) == 0.1
    assert cfg.range_sigma(("lv", "b1"), 0.5) == 0.5

"""The onboard controller takes what the mission knows into its estimator: the modem frame's rounding, the start."""

from __future__ import annotations

import dataclasses
import math

import pytest

from coopnav.comms import FLOAT64, MICROMODEM_32, MINI_96
from coopnav.errors import ConfigError
from coopnav.estimators.closed_form import ClosedFormConfig
from coopnav.estimators.ekf import EkfConfig
from coopnav.estimators.graph import GraphConfig
from coopnav.onboard import OnboardConfig, OnboardController, with_frame_rounding


def test_a_packed_frame_widens_the_report_noise_by_its_rounding() -> None:
    base = GraphConfig()
    widened = with_frame_rounding(base, MICROMODEM_32)
    # Two rounded ends per increment; the time step at micromodem32's top speed (20.47 m/s).
    q = math.hypot(0.01 / math.sqrt(12.0), 20.47 * 0.01 / math.sqrt(12.0))
    assert widened.odometry.report_sigma_m == pytest.approx(math.hypot(base.odometry.report_sigma_m, math.sqrt(2) * q))
    assert widened.odometry.report_sigma_m > with_frame_rounding(base, MINI_96).odometry.report_sigma_m
    assert with_frame_rounding(base, MINI_96).odometry.report_sigma_m > base.odometry.report_sigma_m
    # Everything else as it was.
    assert widened.odometry.along_sigma_frac == base.odometry.along_sigma_frac
    assert (widened.solver, widened.ranges) == (base.solver, base.ranges)


def test_an_exact_frame_or_a_config_without_odometry_is_left_alone() -> None:
    assert with_frame_rounding(GraphConfig(), FLOAT64) == GraphConfig()
    assert with_frame_rounding(ClosedFormConfig(), MICROMODEM_32) == ClosedFormConfig()
    ekf = with_frame_rounding(EkfConfig(), MICROMODEM_32)
    assert ekf.odometry.report_sigma_m > EkfConfig().odometry.report_sigma_m


def test_the_controllers_estimator_gets_the_widened_noise() -> None:
    ctl = OnboardController(OnboardConfig(estimator="fg-isam2", frame="micromodem32"))
    plain = OnboardController(OnboardConfig(estimator="fg-isam2"))
    got = ctl.estimator.config.odometry.report_sigma_m  # type: ignore[union-attr]
    assert got == with_frame_rounding(plain.estimator.config, MICROMODEM_32).odometry.report_sigma_m  # type: ignore[union-attr]
    assert got > plain.estimator.config.odometry.report_sigma_m  # type: ignore[union-attr]


def test_an_unknown_frame_is_one_line() -> None:
    with pytest.raises(ConfigError, match=r"^frame: frame format 'acomms' is unknown; use one of micromodem32, mini96"):
        OnboardConfig(frame="acomms")


@pytest.mark.parametrize("estimator", ["fg-isam2", "ekf", "closed-form"])
def test_a_known_start_replaces_the_priors_offset_sigma(estimator: str) -> None:
    ctl = OnboardController(OnboardConfig(estimator=estimator, start_offset_sigma_m=5.0))
    default = OnboardController(OnboardConfig(estimator=estimator))
    got, was = ctl.estimator.config.prior, default.estimator.config.prior  # type: ignore[union-attr]
    assert (got.offset_sigma_m, was.offset_sigma_m) == (5.0, 100.0)
    assert dataclasses.replace(got, offset_sigma_m=was.offset_sigma_m) == was


def test_a_bad_start_sigma_is_one_line() -> None:
    with pytest.raises(ConfigError, match=r"^start_offset_sigma_m=-1\.0 m must be > 0"):
        OnboardConfig(start_offset_sigma_m=-1.0)

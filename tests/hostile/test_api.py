"""Hostile API use: records of wrong types, estimates before data, logs that depend on how a scenario is named."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from coopnav.cli.main import main
from coopnav.errors import ConfigError, EstimatorError, MessageError
from coopnav.estimators import registry
from coopnav.estimators.ekf import EkfConfig
from coopnav.estimators.parts import OdometryNoise, RobustKernel
from coopnav.estimators.protocol import Pair
from coopnav.messages import (
    CommsEvent,
    GroundTruth,
    NavSample,
    RangeMeasurement,
    RelativeEstimate,
    StatusReport,
    StatusRequest,
    WaypointCommand,
)
from coopnav.models.drift import DriftPrior
from sim import paths
from sim.engine import Simulation
from sim.scenario import load_scenario

#: One valid record of every class; each field is replaced in turn by values of the wrong type.
VALID: tuple[Any, ...] = (
    NavSample(1.0, "lv", 2.0, 3.0, 4.0, 0.5, 1.5),
    RangeMeasurement(1.0, "lv", "fv", 10.0, 1.0),
    StatusReport(1.0, 2.0, "lv", 1.0, 2.0, 3.0, 0.1, 1.5, (1.0, 2.0), (3.0, 4.0)),
    GroundTruth(1.0, "lv", 2.0, 3.0, 4.0, 0.5),
    RelativeEstimate(1.0, 0.0, 0.0, (1.0, 0.0, 0.0, 1.0), "ok"),
    StatusRequest(1.0, 2.0, "fv", "lv"),
    WaypointCommand(1.0, "lv", 2.0, 3.0, 1.5, "transit"),
    CommsEvent(1.0, "sent", "range", "lv", "fv", "r=10"),
)

#: Wrong values by the kind of field they are put into.
WRONG: dict[type, tuple[Any, ...]] = {
    float: ("10", True, None, [1.0], b"1"),
    str: (10, None, b"lv", 1.5),
    tuple: ("ab", (1.0, "x"), (1.0,), 5.0),
}


def _cases() -> list[Any]:
    cases = []
    for record in VALID:
        for f in dataclasses.fields(record):
            kind = type(getattr(record, f.name))
            for bad in WRONG[kind]:
                cls = type(record).__name__
                cases.append(pytest.param(record, f.name, bad, id=f"{cls}.{f.name}={bad!r}"))
    return cases


@pytest.mark.parametrize(("record", "field", "bad"), _cases())
def test_wrong_type_is_a_message_error_naming_the_field(record: Any, field: str, bad: Any) -> None:
    cls = type(record).__name__
    with pytest.raises(MessageError, match=rf"^{cls}\.{field}\b") as caught:
        dataclasses.replace(record, **{field: bad})
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("value", [np.float64(1.0), np.float32(2.0), np.int64(3), 4])
def test_numpy_and_int_numbers_are_numbers(value: Any) -> None:
    assert RangeMeasurement(value, "lv", "fv", value, value).range_m == value


def test_an_int_too_large_for_a_float_is_named_not_printed() -> None:
    with pytest.raises(MessageError, match=r"^NavSample\.north is an integer of \d+ bits, too large for a float"):
        NavSample(0.0, "lv", 10**5000, 0.0, 0.0, 0.0, 1.0)


# --- estimator settings that overflowed -------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "message"),
    [
        # 1e308 squared: OverflowError building the EKF's prior covariance.
        (lambda: DriftPrior(origin_sigma_m=1e308), r"^origin_sigma_m=1e\+308 m is above the limit of 4\.0075e\+07 m"),
        (lambda: DriftPrior(offset_sigma_m=1e308), r"^offset_sigma_m=1e\+308 m is above the limit"),
        # NaN covariances out of the EKF's process noise.
        (
            lambda: EkfConfig(drift_walk_per_sqrt_s=1e308),
            r"^drift_walk_per_sqrt_s=1e\+308 1/sqrt\(s\) is above the limit of 1 ",
        ),
        (
            lambda: EkfConfig(scale_walk_per_sqrt_s=1e308),
            r"^scale_walk_per_sqrt_s=1e\+308 1/sqrt\(s\) is above the limit",
        ),
        (
            lambda: EkfConfig(offset_rate_percent_dt=1e308),
            r"^offset_rate_percent_dt=1e\+308 % is above the limit of 100 %",
        ),
        # GTSAM's "indeterminate linear system" (a RuntimeError) out of the factor graph.
        (lambda: OdometryNoise(along_sigma_frac=1e15), r"^along_sigma_frac=1e\+15 is above the limit of 1 "),
        (lambda: OdometryNoise(cross_sigma_frac=1e15), r"^cross_sigma_frac=1e\+15 is above the limit of 1 "),
        (
            lambda: OdometryNoise(heading_walk_deg_per_sqrt_h=1e15),
            r"^heading_walk_deg_per_sqrt_h=1e\+15 deg/sqrt\(h\) is above",
        ),
        (lambda: RobustKernel(k=1e308), r"^k=1e\+308 is above the limit of 100 .*use kind 'none'"),
    ],
)
def test_estimator_settings_above_the_limit(build: Any, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        build()


def test_an_indeterminate_factor_graph_is_an_estimator_error() -> None:
    # A 10,000 km gauge prior leaves fg-batch's graph indeterminate on this log (its information,
    # 1e-14 per m^2, is below the rounding of a millimetre odometry factor's 1e6): GTSAM's
    # many-line RuntimeError used to end `coopnav smooth` in a traceback. (300 m used to do it too,
    # through the covariance's Cholesky elimination, which squared the condition; now QR. 1,000 km,
    # 1e-12 per m^2, did while the delayed start placed the LV's track at its sixth range; placed
    # once the ranges settle it, as now, that graph is solved, only just.)
    scenario = load_scenario(paths.SCENARIOS_DIR / "thesis-correction-ranging.toml").with_overrides(duration_s=120.0)
    stream: list[Any] = []
    Simulation(scenario).run(stream.append)
    spec = registry.spec("fg-batch")
    config = dataclasses.replace(spec.default_config(Pair()), prior=DriftPrior(origin_sigma_m=1e7), calibrate="off")
    est = spec.make(Pair(), config)

    def replay() -> None:
        for msg in stream:
            est.add(msg)
        est.finalize()
        est.estimate()

    with pytest.raises(
        EstimatorError, match=r"^the factor graph is indeterminate near x\d+: .*origin_sigma_m"
    ) as caught:
        replay()
    assert "\n" not in str(caught.value)


# --- estimates before data -----------------------------------------------------------------------


@pytest.mark.parametrize("name", registry.names())
def test_estimate_before_data_is_the_prior(name: str) -> None:
    pair = Pair(fv="fv", lv="lv")
    prior = registry.spec(name).default_config(pair).prior
    est = registry.make_estimator(name, pair)
    for before in (est.estimate(), est.estimate(5.0)):
        assert before.status == "prior"
        assert before.offset_north == before.offset_east == 0.0
        # The prior's covariance: at least the unknown DR offset's variance on each axis, never zero.
        assert np.all(np.diag(before.cov) >= prior.offset_sigma_m**2)
        assert float(np.min(np.linalg.eigvalsh(before.cov))) > 0.0
    est.add(NavSample(0.0, "fv", 0.0, 0.0, 5.0, 0.0, 1.0))  # DR alone constrains nothing
    assert est.estimate().status == "prior"


# --- the same log however the scenario is named --------------------------------------------------


def test_log_bytes_do_not_depend_on_the_scenario_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # thesis-correction names a mission file relative to itself: the base_dir the header used to embed.
    name = "thesis-correction"
    absolute = paths.SCENARIOS_DIR / f"{name}.toml"
    runs = {"absolute": str(absolute), "bundled": name}
    args = ["--duration", "5", "--seed", "7"]
    for how, scenario in runs.items():
        assert main(["sim", scenario, "--out", str(tmp_path / how), *args]) == 0
    monkeypatch.chdir(paths.SCENARIOS_DIR)
    assert main(["sim", f"{name}.toml", "--out", str(tmp_path / "relative"), *args]) == 0
    capsys.readouterr()
    logs = {how: (tmp_path / how / "mission.bag").read_bytes() for how in ("absolute", "bundled", "relative")}
    assert logs["absolute"] == logs["bundled"] == logs["relative"]
    assert str(paths.SCENARIOS_DIR).encode() not in logs["absolute"]
    assert b"base_dir" not in logs["absolute"]

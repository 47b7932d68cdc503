"""The closed-loop FTL follower in the simulator: separation, states, messages, the onboard estimators."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from coopnav.errors import ConfigError
from coopnav.estimators.closed_form import ClosedFormConfig
from coopnav.messages import CommsEvent, Message
from coopnav.planner.ftl_config import OffsetRule
from sim.engine import Simulation
from sim.ftl_behaviour import FtlBehaviourConfig, FtlFollowerBehaviour
from sim.scenario import SCENARIOS_DIR, Scenario, VehicleConfig, load_scenario, scenario_from_mapping


@dataclass(frozen=True, slots=True)
class Flown:
    separation_m: np.ndarray[Any, np.dtype[np.float64]]
    error_m: np.ndarray[Any, np.dtype[np.float64]]
    states: Counter[str]
    sent: int
    behaviour: FtlFollowerBehaviour


def fly(scenario: Scenario) -> Flown:
    """Fly a scenario, sampling the true separation, the FV's LV-estimate error and its state every log tick."""
    sim = Simulation(scenario)
    lv = next(v for v in sim.vehicles if v.cfg.role == "leader")
    fv = next(v for v in sim.vehicles if v.cfg.role == "ftl")
    behaviour = fv.behaviour
    assert isinstance(behaviour, FtlFollowerBehaviour)
    sep: list[float] = []
    err: list[float] = []
    states: Counter[str] = Counter()
    sent = 0

    def sink(msg: Message) -> None:
        nonlocal sent
        if isinstance(msg, CommsEvent) and msg.kind == "sent":
            sent += 1

    def tick(_: Simulation) -> None:
        rel = (lv.state.north - fv.state.north, lv.state.east - fv.state.east)
        sep.append(math.hypot(*rel))
        states[behaviour.state] += 1
        est = behaviour.controller.follower.lv_estimate
        if est is not None:
            err.append(math.hypot(est[0] - fv.dr.north - rel[0], est[1] - fv.dr.east - rel[1]))

    sim.run(sink, on_log_tick=tick)
    return Flown(np.array(sep), np.array(err), states, sent, behaviour)


def with_estimator(scenario: Scenario, estimator: str) -> Scenario:
    vehicles = tuple(
        dataclasses.replace(v, ftl=dataclasses.replace(v.ftl, estimator=estimator)) if v.ftl is not None else v
        for v in scenario.vehicle
    )
    return dataclasses.replace(scenario, vehicle=vehicles)


def test_thesis_raster_closed_loop_keeps_clear_and_follows() -> None:
    scenario = load_scenario(SCENARIOS_DIR / "thesis-raster.toml").with_overrides(duration_s=400.0)
    run = fly(scenario)
    assert run.behaviour.config.estimator == "none"
    assert len(run.separation_m) == 401  # t = 0, 1, ..., 400
    d_min = run.behaviour.config.follower.ftl.d_min_m
    assert run.separation_m.min() >= d_min  # measured 11.7 m
    assert float(run.separation_m.mean()) == pytest.approx(14.7, abs=2.0)
    following = run.states["follow"] + run.states["complete_track"]
    assert run.states["follow"] / 401 > 0.6
    assert following / 401 > 0.9
    assert run.states["loiter"] == 0
    # Perfect comms: a handful of requests, the LV's unasked reports do the rest.
    follower = run.behaviour.controller.follower
    assert 1 <= follower.status_requests <= 5  # measured 3
    assert (follower.range_requests, follower.procedures) == (0, 0)
    assert 5 <= run.sent <= 20  # measured 10 packets in 400 s
    assert float(run.error_m.mean()) < 4.0  # only the prediction's error: no DR drift (measured 2.2 m)


def with_rule(scenario: Scenario, rule: OffsetRule, sigmas: float) -> Scenario:
    """The scenario with the FTL planner's uncertainty allowance set (``offset_rule``, ``offset_sigmas``)."""

    def changed(v: VehicleConfig) -> VehicleConfig:
        if v.ftl is None:
            return v
        ftl = dataclasses.replace(v.ftl.follower.ftl, offset_rule=rule, offset_sigmas=sigmas)
        follower = dataclasses.replace(v.ftl.follower, ftl=ftl)
        return dataclasses.replace(v, ftl=dataclasses.replace(v.ftl, follower=follower))

    return dataclasses.replace(scenario, vehicle=tuple(map(changed, scenario.vehicle)))


@pytest.fixture(scope="module")
def drift_errors() -> dict[str, Flown]:
    # The estimators' accuracy on the geometry the thesis's rule flies (3 sigma of the largest
    # uncertainty astern): the scenario's chance constraint ('along') keeps the FV straight astern,
    # which the next test measures apart.
    drift = with_rule(load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=600.0), "largest", 3.0)
    return {est: fly(with_estimator(drift, est)) for est in ("fg-isam2", "ekf", "none")}


@pytest.mark.xfail(
    strict=True,
    reason="open in issue 16: with offset_rule='along' the FV flies straight astern "
    "for the first minutes, where ranges see the bearing worst; the EKF's mean error is 10.9 m",
)
def test_the_ekf_keeps_the_lv_estimate_close_under_the_along_rule() -> None:
    drift = load_scenario(SCENARIOS_DIR / "ftl-drift.toml").with_overrides(duration_s=600.0)
    run = fly(with_estimator(drift, "ekf"))
    assert run.behaviour.config.follower.ftl.offset_rule == "along"
    assert run.separation_m.min() >= run.behaviour.config.follower.ftl.d_min_m  # measured 15.3 m: it keeps clear
    assert float(run.error_m.mean()) < 6.0  # the bound the 'largest' geometry meets (measured 4.6 m)


@pytest.mark.parametrize(
    ("estimator", "max_error_m", "mean_error_m"),
    [
        # The delayed global start holds the ranges until they settle the placement
        # (placement_gate): on this straight-astern geometry the 18th, at t = 540 s, so for nine of
        # these ten minutes the FV flies on the reports alone and the errors are DR's (measured
        # max 14.61 m, mean 6.58 m; 'none' 15.52 / 6.75 m). Placed from the sixth range, it had
        # been 4.0 m here, and the Monte Carlo's missions 8 and 20 met the LV (the gate's module).
        ("fg-isam2", 16.0, 7.0),
        # With the scenario's known start (5 m) the EKF keeps d_min too (it came within 6.1 m of the
        # LV with the 100 m unknown-offset default).
        ("ekf", 18.0, 6.0),
    ],
)  # fmt: skip
def test_drift_onboard_estimator_keeps_the_lv_estimate_close(
    drift_errors: dict[str, Flown], estimator: str, max_error_m: float, mean_error_m: float
) -> None:
    run = drift_errors[estimator]
    # Measured on seed 1 over 600 s: factor graph 14.6 / 6.6 m, EKF 14.6 / 4.6 m (max / mean).
    assert float(run.error_m.max()) < max_error_m
    assert float(run.error_m.mean()) < mean_error_m
    assert run.behaviour.controller.follower.range_requests == 20  # one every 30 s
    assert run.behaviour.controller.correction is not None
    assert run.separation_m.min() >= run.behaviour.config.follower.ftl.d_min_m


def test_drift_without_an_estimator_is_worse(drift_errors: dict[str, Flown]) -> None:
    none = float(drift_errors["none"].error_m.mean())  # measured 6.75 m
    assert drift_errors["none"].behaviour.controller.correction is None
    assert none > 1.4 * float(drift_errors["ekf"].error_m.mean())
    # The graph waits for its placement most of these ten minutes (the test above): never worse.
    assert none > float(drift_errors["fg-isam2"].error_m.mean())


def raster_table() -> dict[str, Any]:
    return tomllib.loads((SCENARIOS_DIR / "thesis-raster.toml").read_text())


def test_scenario_ftl_table_is_read() -> None:
    scenario = scenario_from_mapping(raster_table(), "thesis-raster.toml")
    fv = scenario.vehicle[1]
    assert fv.role == "ftl"
    assert fv.ftl is not None
    assert fv.ftl == FtlBehaviourConfig(leader="lv", estimator="none", follower=fv.ftl.follower)
    assert (fv.ftl.follower.ftl.safety_margin_m, fv.ftl.follower.ftl.lv_error_rate_percent_dt) == (7.2, 0.0)


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("speed", 2.0, r"\.vehicle\[1\]\.ftl: unknown key 'speed'; allowed keys: estimator, estimator_config, fol"),
        ("leader", "auv9", r"x\.toml: vehicle 'fv' refers to unknown vehicle 'auv9'; known: \['fv', 'lv'\]"),
        (
            "estimator",
            "kalman",
            r"ftl: estimator='kalman' is unknown; choose one of 'closed-form', 'ekf', 'fg-isam2', "
            r"'fg-fixed-lag', or none$",
        ),
        ("estimator", "fg-batch", r"ftl: estimator='fg-batch' only runs offline \(a batch solve per estimate\); ch"),
        ("estimator_config", {"min_baseline_m": 20.0}, r"ftl\.estimator_config: estimator is 'none'; name an est"),
    ],
)
def test_scenario_ftl_errors(key: str, value: object, match: str) -> None:
    data = copy.deepcopy(raster_table())
    data["vehicle"][1]["ftl"][key] = value
    with pytest.raises(ConfigError, match=match):
        scenario_from_mapping(data, "x.toml")


def test_scenario_ftl_follower_errors_name_the_key() -> None:
    data = copy.deepcopy(raster_table())
    data["vehicle"][1]["ftl"]["follower"] = {"status_timeout_s": -1.0}
    with pytest.raises(ConfigError, match=r"vehicle\[1\]\.ftl\.follower: status_timeout_s=-1\.0 s must be > 0"):
        scenario_from_mapping(data, "x.toml")


def test_scenario_estimator_config_table_is_the_estimators_config() -> None:
    data = copy.deepcopy(raster_table())
    data["vehicle"][1]["ftl"] |= {"estimator": "closed-form", "estimator_config": {"min_baseline_m": 20.0}}
    ftl = scenario_from_mapping(data, "x.toml").vehicle[1].ftl
    assert ftl is not None
    assert ftl.estimator_config == ClosedFormConfig(min_baseline_m=20.0)
    behaviour = FtlFollowerBehaviour("fv", ftl)
    assert behaviour.controller.config.estimator_config == ClosedFormConfig(min_baseline_m=20.0)


@pytest.mark.parametrize(
    ("estimator", "table", "match"),
    [
        ("closed-form", {"min_baseline_m": -1.0}, r"ftl\.estimator_config: min_baseline_m=-1\.0 m must be > 0"),
        ("closed-form", {"pair": {}}, r"ftl\.estimator_config: unknown key 'pair'; allowed keys: method, min_bas"),
        ("fg-isam2", {"mode": "batch"}, r"ftl\.estimator_config: unknown key 'mode'"),  # the name fixes the mode
    ],
)
def test_scenario_estimator_config_errors_name_the_key(estimator: str, table: dict[str, Any], match: str) -> None:
    data = copy.deepcopy(raster_table())
    data["vehicle"][1]["ftl"] |= {"estimator": estimator, "estimator_config": table}
    with pytest.raises(ConfigError, match=match):
        scenario_from_mapping(data, "x.toml")

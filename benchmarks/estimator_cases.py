"""The estimator benchmark's cases: message streams with the truth to score them against.

A case is what the FV had (its own DR, the LV's status reports or DR, the
ranges), the times to score at, the true correction there, and the Cramér-Rao
bound there. Three scenarios:

* ``thesis-study``: the MATLAB model's 49 compass-bias combinations on the
  Fig. 46 layout, two exact ranges each, scored at the last TP (the thesis's
  residual);
* ``sim-correction``: the simulator's correction scenario with dynamics and a
  range every modem cycle (``sim/scenarios/thesis-correction-ranging.toml``),
  scored at the end of every test-point procedure and at the end;
* ``sim-correction-spurious``: the same with p = 0.4 spurious ranges of up to 20 m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from coopnav.crlb import bias_only_bound, geometry_from_tracks
from coopnav.frames import FloatArray
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport
from coopnav.models.drift import DriftPrior, drift_matrix
from sim.engine import Simulation
from sim.scenario import SCENARIOS_DIR, Scenario, load_scenario
from sim.study.config import StudyConfig
from sim.study.sweeps import run_study

#: Nominal range sigma the estimators assume for the MATLAB model's exact ranges.
STUDY_RANGE_SIGMA_M = 1.0
SIM_SCENARIO = SCENARIOS_DIR / "thesis-correction-ranging.toml"
SPURIOUS_P = 0.4
SPURIOUS_MAX_M = 20.0


@dataclass(frozen=True, slots=True)
class Case:
    """One run to estimate and score.

    Attributes:
        stream: The messages the estimators get, in order.
        times: Times to score at, ``(Q,)``.
        truth: True correction there, ``(Q, 2)``.
        crlb: Smoothing Cramér-Rao bound there, ``(Q, 2, 2)``.
    """

    stream: tuple[Message, ...]
    times: FloatArray
    truth: FloatArray
    crlb: FloatArray


def study_cases(prior: DriftPrior) -> list[Case]:
    """The 49 runs of the thesis study at its defaults, as message streams.

    Args:
        prior: The drift prior (for the bound).

    Returns:
        One case per bias combination.
    """
    cfg = StudyConfig()
    result = run_study(cfg)
    rnd = result.rounds[0]
    legs = np.concatenate([[cfg.dr_time_s], cfg.transit_times_s()])
    starts = np.cumsum(legs) + cfg.delay_s * np.arange(len(legs))
    ends = starts + cfg.delay_s
    h, v = cfg.heading_rad, cfg.speed_mps
    cases = []
    for r in range(len(result.lv_bias_deg)):
        stream: list[Message] = [NavSample(0.0, "lv", 0.0, 0.0, 0.0, h, v), NavSample(0.0, "fv", 0.0, 0.0, 0.0, h, v)]
        fv_prev = np.zeros(2)
        for k in range(len(legs)):
            for t, lv_p, fv_p in ((starts[k], rnd.lv_intended_start[r, k], rnd.fv_intended_start[r, k]),
                                  (ends[k], rnd.lv_intended_end[r, k], rnd.fv_intended_end[r, k])):  # fmt: skip
                leg = fv_p - fv_prev
                course = math.atan2(leg[1], leg[0]) if np.hypot(*leg) > 0 else h
                stream.append(NavSample(float(t), "lv", float(lv_p[0]), float(lv_p[1]), 0.0, h, v))
                stream.append(NavSample(float(t), "fv", float(fv_p[0]), float(fv_p[1]), 0.0, course, v))
                fv_prev = fv_p
            stream.append(RangeMeasurement(float(ends[k]), "fv", "lv", float(rnd.ranges_m[r, k]), STUDY_RANGE_SIGMA_M))
        geo = geometry_from_tracks(ends, rnd.fv_intended_end[r], rnd.lv_intended_end[r], (0, 0), (0, 0), 0.0,
                                   STUDY_RANGE_SIGMA_M)  # fmt: skip
        m_end = drift_matrix(rnd.lv_intended_end[r, -1], rnd.fv_intended_end[r, -1])
        # The MATLAB turns each true track by +bias: measured minus true heading is -bias.
        crlb = bias_only_bound(-math.radians(result.lv_bias_deg[r]), -math.radians(result.fv_bias_deg[r]), geo,
                               m_end[None], math.radians(prior.compass_bias_sigma_deg))  # fmt: skip
        cases.append(Case(tuple(stream), ends[-1:], rnd.relative_error[r][None], crlb))
    return cases


def sim_scenario(spurious: bool) -> Scenario:
    """The simulator scenario of ``sim-correction`` (or its spurious-range variant)."""
    scenario = load_scenario(SIM_SCENARIO)
    if spurious:
        modem = dataclasses.replace(scenario.modem, p_spurious=SPURIOUS_P, max_spurious_m=SPURIOUS_MAX_M)
        scenario = dataclasses.replace(scenario, modem=modem)
    return scenario


def _series(records: list[Message], cls: type[GroundTruth] | type[NavSample], vehicle: str) -> FloatArray:
    return np.array([(r.t, r.north, r.east) for r in records if isinstance(r, cls) and r.vehicle == vehicle])


def _at(series: FloatArray, t: FloatArray) -> FloatArray:
    return np.stack([np.interp(t, series[:, 0], series[:, k]) for k in (1, 2)], axis=-1)


def sim_case(scenario: Scenario, seed: int, prior: DriftPrior) -> Case:
    """Simulate one seed and turn it into the FV's onboard stream plus truth and bound.

    The scenario's DR error is a compass bias per vehicle and nothing else, so the
    bound is :func:`coopnav.crlb.bias_only_bound`.

    The stream holds what the FV really has: its own DR, the LV's status
    reports as received, and its ranges; the truth and the LV's DR are kept for
    scoring only.

    Args:
        scenario: The scenario.
        seed: The seed.
        prior: The drift prior (for the bound).

    Returns:
        The case.
    """
    records: list[Message] = []
    Simulation(scenario.with_overrides(seed=seed)).run(records.append)
    lv_cfg, fv_cfg = (next(v for v in scenario.vehicle if v.name == n) for n in ("lv", "fv"))
    stream = tuple(
        r for r in records
        if (isinstance(r, NavSample) and r.vehicle == "fv") or isinstance(r, StatusReport | RangeMeasurement)
    )  # fmt: skip
    truth_s = {v: _series(records, GroundTruth, v) for v in ("lv", "fv")}
    dr_s = {v: _series(records, NavSample, v) for v in ("lv", "fv")}
    procedure_ends = [r.t for r in records if isinstance(r, RelativeEstimate)]
    times = np.array([*procedure_ends, dr_s["fv"][-1, 0]])

    def error(v: str, t: FloatArray) -> FloatArray:
        return _at(truth_s[v], t) - _at(dr_s[v], t)

    truth = error("lv", times) - error("fv", times)
    ranges = [r for r in records if isinstance(r, RangeMeasurement)]
    t_r = np.array([r.t for r in ranges])
    dz = fv_cfg.dynamics.depth_m - lv_cfg.dynamics.depth_m
    sigma = scenario.modem.range_sigma_m
    geo = geometry_from_tracks(t_r, _at(dr_s["fv"], t_r), _at(dr_s["lv"], t_r), dr_s["fv"][0, 1:], dr_s["lv"][0, 1:],
                               dz, sigma)  # fmt: skip
    m_q = drift_matrix(_at(dr_s["lv"], times) - dr_s["lv"][0, 1:], _at(dr_s["fv"], times) - dr_s["fv"][0, 1:])
    bound = bias_only_bound(math.radians(lv_cfg.nav_error.compass_bias_deg),
                            math.radians(fv_cfg.nav_error.compass_bias_deg), geo, m_q,
                            math.radians(prior.compass_bias_sigma_deg))  # fmt: skip
    return Case(stream, times, truth, bound)

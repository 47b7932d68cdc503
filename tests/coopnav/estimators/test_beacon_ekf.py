"""Tests for coopnav.estimators.beacon_ekf: convergence, range unknowns, Jacobians, gate, config.

One vehicle circles among three beacons; its DR is the truth turned about the
start by a compass bias and started 3 m off; ranges are the true ones plus
seeded Gaussian noise (and a bias or scale where a test says).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from tolerances import forward_difference_tolerance

from coopnav.errors import ConfigError, EstimatorError
from coopnav.estimators.beacon_ekf import BeaconEkf, BeaconEkfConfig
from coopnav.estimators.parts import RangeModel
from coopnav.frames import FloatArray, rotate
from coopnav.messages import Message, NavSample, RangeMeasurement
from coopnav.models.drift import DriftPrior

BEACONS = {"a": (0.0, 0.0), "b": (100.0, 0.0), "c": (50.0, 90.0)}
CENTRE, RADIUS, PERIOD_S = (50.0, 40.0), 30.0, 300.0
DURATION_S = 600
BIAS_DEG = 4.0
START_OFFSET = (2.0, -2.0)
NOISE_M = 0.2


def scenario(
    bias: dict[str, float] | None = None,
    scale: float = 0.0,
    outlier_at: float | None = None,
    dr_jump: tuple[float, float, float] | None = None,
) -> tuple[list[Message], FloatArray]:
    t = np.arange(0, DURATION_S + 1, 1.0)
    w = 2.0 * math.pi / PERIOD_S
    ring = np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)
    pos = np.array(CENTRE) + RADIUS * ring
    vel = RADIUS * w * np.stack([-ring[:, 1], ring[:, 0]], axis=-1)
    beta = math.radians(BIAS_DEG)
    dr = pos[0] + np.array(START_OFFSET) + rotate(pos - pos[0], beta)
    if dr_jump is not None:  # (time, north, east): the DR jumps there and carries on from the new place
        dr[t >= dr_jump[0]] += np.array(dr_jump[1:])
    heading = np.arctan2(vel[:, 1], vel[:, 0]) + beta
    msgs: list[Message] = [
        NavSample(ti, "auv", p[0], p[1], 0.0, h, RADIUS * w)
        for ti, p, h in zip(t.tolist(), dr.tolist(), heading.tolist(), strict=True)
    ]
    rng = np.random.default_rng(7)
    for i, ti in enumerate(t.tolist()):
        if ti == 0 or int(ti) % 3:
            continue
        name = "abc"[(i // 3) % 3]
        true = float(np.linalg.norm(pos[i] - np.array(BEACONS[name])))
        z = true * (1.0 + scale) + (bias or {}).get(name, 0.0) + NOISE_M * rng.standard_normal()
        z += 50.0 if ti == outlier_at else 0.0
        msgs.append(RangeMeasurement(ti + 0.5, "auv", name, z, NOISE_M))
    msgs.sort(key=lambda m: m.t)  # type: ignore[union-attr]
    return msgs, pos


def run(msgs: list[Message], **kwargs: object) -> BeaconEkf:
    cfg = BeaconEkfConfig(beacons=BEACONS, prior=DriftPrior(origin_sigma_m=5.0, compass_bias_sigma_deg=10.0), **kwargs)  # type: ignore[arg-type]
    ekf = BeaconEkf(cfg)
    for m in msgs:
        ekf.add(m)
    return ekf


def final_error(ekf: BeaconEkf, pos: FloatArray) -> FloatArray:
    track = ekf.trajectory()
    return np.asarray(np.hypot(*(track.positions - pos).T), dtype=np.float64)


def test_converges_from_a_wrong_start() -> None:
    msgs, pos = scenario()
    ekf = run(msgs)
    err = final_error(ekf, pos)
    assert err[0] == pytest.approx(math.hypot(*START_OFFSET))
    assert float(np.sqrt(np.mean(err[-200:] ** 2))) < 0.5  # from 2.8 m off, 0.2 m range noise
    assert ekf.accepted == 199  # the last range, at 600.5 s, waits for DR that never comes
    assert ekf.rejected == 0
    assert ekf.trajectory().t.size == DURATION_S + 1


def test_range_bias_and_scale_recovered() -> None:
    biases = {"a": 1.0, "b": 2.0, "c": -0.5}
    msgs, pos = scenario(bias=biases)
    ekf = run(msgs, ranges=RangeModel(bias=True))
    for name, b in ekf.biases_m().items():
        assert b == pytest.approx(biases[name], abs=0.25)
    assert float(np.sqrt(np.mean(final_error(ekf, pos)[-200:] ** 2))) < 0.4
    msgs, pos = scenario(scale=0.05)
    ekf = run(msgs, ranges=RangeModel(scale=True))
    assert ekf.range_scale() == pytest.approx(0.05, abs=0.005)
    assert ekf.biases_m() == {}


def test_gate_rejects_an_outlier() -> None:
    msgs, pos = scenario(outlier_at=300.0)
    ekf = run(msgs)
    assert ekf.rejected == 1
    assert float(np.max(final_error(ekf, pos)[300:])) < 0.6


def test_a_lock_out_after_a_dr_jump_recovers(caplog: pytest.LogCaptureFixture) -> None:
    # The DR jumps 100 m mid-log: the filter follows it, and the gate rejects every range from then
    # on. After gate.lockout of them in a row, a robust fix on those ranges places it again.
    msgs, pos = scenario(dr_jump=(300.0, 80.0, -60.0))
    with caplog.at_level(logging.WARNING, logger="coopnav.estimators.beacon_ekf"):
        ekf = run(msgs)
    lockout = ekf.config.gate.lockout
    assert ekf.reinitialised == 1
    recovered = [r for r in caplog.records if "re-initialised" in r.message]
    assert len(recovered) == 1
    t_fix = float(recovered[0].message.split(" s:")[0].removeprefix("t="))
    # Every range after the recovery is used: the filter up to it rejected as many as the whole log.
    before = run([m for m in msgs if m.t <= t_fix + 1.0])  # type: ignore[union-attr]
    assert before.reinitialised == 1
    assert ekf.rejected == before.rejected >= lockout
    assert ekf.accepted + ekf.rejected == 199
    err = final_error(ekf, pos)
    assert float(np.min(err[300 : int(t_fix)])) > 50.0  # locked out, 100 m off, until the fix
    assert float(np.max(err[int(t_fix) + 1 :])) < 1.0
    assert float(np.sqrt(np.mean(err[-200:] ** 2))) < 0.5


def test_jacobian_matches_numerical() -> None:
    ekf = run(scenario()[0][:50], ranges=RangeModel(bias=True, scale=True))
    x = ekf.state + np.array([1.0, -2.0, 0.1, 0.3, -0.2, 0.1, 0.02])
    step = 1e-7
    for beacon, where in BEACONS.items():
        hx, jacobian = ekf.measurement_model(beacon)
        numeric = []
        for i in range(x.size):
            dx = np.zeros(x.size)
            dx[i] = step
            numeric.append((hx(x + dx)[0] - hx(x)[0]) / step)
        # (1 + scale) * distance + bias: curvature (1 + scale) / distance along any step; each
        # evaluation rounds two differences, two squares, a sum, a root, the scale and the bias
        # on values up to the position plus the range (``tolerances``: 4-6 um here; measured
        # 0.14 um; a missing bias or scale column is 1 or 40-95 m off).
        distance = float(np.hypot(*(x[:2] - np.array(where))))
        size = float(np.max(np.abs(x[:2]))) + float(hx(x)[0])
        tol = forward_difference_tolerance(step, size, (1.0 + abs(float(x[-1]))) / distance, n_ops=8)
        np.testing.assert_allclose(jacobian(x)[0], numeric, rtol=0.0, atol=tol)


def test_a_repeated_or_late_dr_sample_keeps_the_track_in_time_order() -> None:
    """One filtered pose per DR time, increasing: a repeat takes the newest state, a late sample adds none."""
    msgs, _ = scenario()
    navs = [m for m in msgs if isinstance(m, NavSample)]
    ekf = run([*msgs[:40], navs[5], navs[12], *msgs[40:]])  # a stale copy of a sample, then an older one
    ref = run(msgs)
    track, expected = ekf.trajectory(), ref.trajectory()
    np.testing.assert_array_equal(track.t, expected.t)
    np.testing.assert_array_equal(track.positions, expected.positions)
    last = max(m.t for m in msgs[:40] if isinstance(m, NavSample))
    repeat = next(m for m in msgs[:40] if isinstance(m, NavSample) and m.t == last)
    again = run([*msgs[:40], repeat, *msgs[40:]])
    np.testing.assert_array_equal(again.trajectory().t, expected.t)
    assert again.estimate(last) == ref.estimate(last)


def test_other_messages_counted_and_early_ranges_dropped() -> None:
    ekf = BeaconEkf(BeaconEkfConfig(beacons=BEACONS))
    with pytest.raises(EstimatorError, match="no DR yet"):
        ekf.trajectory()
    ekf.add(RangeMeasurement(0.0, "auv", "a", 10.0, 1.0))
    ekf.add(NavSample(1.0, "auv", 0.0, 0.0, 0.0, 0.0, 1.0))
    ekf.add(NavSample(1.0, "other", 0.0, 0.0, 0.0, 0.0, 1.0))
    ekf.add(RangeMeasurement(1.0, "auv", "other", 10.0, 1.0))
    assert ekf.early_ranges == 1
    assert ekf.ignored == {"NavSample (other vehicle)": 1, "RangeMeasurement": 1}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"beacons": {}}, "beacons={}: give at least one"),
        ({"beacons": {"a": (1.0,)}}, r"beacons\['a'\]=\(1.0,\): give"),
    ],
)
def test_config_errors(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        BeaconEkfConfig(**{"beacons": BEACONS, **kwargs})  # type: ignore[arg-type]

"""Tests for coopnav.estimators.closed_form: the streaming two-point and multi-point corrections.

The LV is parked at its DR origin and the FV drives straight legs between
hand-picked corners, so every TP ``d = FV DR - LV DR`` is a round number and
each expected correction is the batch function itself
(:func:`~coopnav.correction.two_point_correction`,
:func:`~coopnav.correction.multi_point_correction`) on those TPs.
"""

from __future__ import annotations

import itertools
import logging
import math

import numpy as np
import pytest

from coopnav.correction import multi_point_correction, two_point_correction
from coopnav.errors import ConfigError
from coopnav.estimators.closed_form import ClosedFormConfig, ClosedFormEstimator
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate
from coopnav.models.drift import DriftPrior

LV_DEPTH, FV_DEPTH = 5.0, 15.0
DZ = FV_DEPTH - LV_DEPTH
TRUE_C = (2.0, -3.0)  # e_LV - e_FV: what the estimators must find
SIGMA_M = 0.5
PRIOR = DriftPrior(origin_sigma_m=2.0, offset_sigma_m=2.0)


def fv_at(corners: list[tuple[float, float, float]], t: float) -> tuple[float, float]:
    """The FV's DR position at ``t`` on the piecewise-straight path through ``(t, north, east)`` corners."""
    for (t0, n0, e0), (t1, n1, e1) in itertools.pairwise(corners):
        if t0 <= t <= t1:
            w = (t - t0) / (t1 - t0)
            return (n0 + w * (n1 - n0), e0 + w * (e1 - e0))
    raise AssertionError(f"t={t} is off the path")


def feed(
    est: ClosedFormEstimator,
    corners: list[tuple[float, float, float]],
    range_times: list[float],
    perturb: list[float] | None = None,
    fv_depth: float = FV_DEPTH,
) -> list[RangeMeasurement]:
    """Feed a parked LV, the FV's corner samples and ranges consistent with ``TRUE_C`` (plus ``perturb``)."""
    msgs: list[Message] = [NavSample(corners[0][0], "lv", 0.0, 0.0, LV_DEPTH, 0.0, 0.0)]
    for (t0, n0, e0), (t1, n1, e1) in itertools.pairwise(corners):
        heading, speed = math.atan2(e1 - e0, n1 - n0), math.hypot(n1 - n0, e1 - e0) / (t1 - t0)
        msgs.append(NavSample(t0, "fv", n0, e0, fv_depth, heading, speed))
    t_end, n_end, e_end = corners[-1]
    msgs.append(NavSample(t_end, "fv", n_end, e_end, fv_depth, 0.0, 0.0))
    ranges = []
    for k, t in enumerate(range_times):
        d = fv_at(corners, t)
        true_h = math.hypot(d[0] - TRUE_C[0], d[1] - TRUE_C[1])
        r = math.hypot(true_h, fv_depth - LV_DEPTH) + (perturb[k] if perturb else 0.0)
        ranges.append(RangeMeasurement(t, "fv", "lv", r, SIGMA_M))
    for m in [*msgs, *ranges]:
        est.add(m)
    return ranges


EAST_LEG = [(0.0, 100.0, 0.0), (200.0, 100.0, 200.0)]  # 1 m/s east, 100 m north of the LV


def test_two_point_reproduces_the_batch_function() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    r = feed(est, EAST_LEG, [0.0, 100.0])
    expected = two_point_correction(
        (100.0, 0.0), (100.0, 100.0), r[0].range_m, r[1].range_m, depth1_m=DZ, depth2_m=DZ,
        prior=(0.0, 0.0), range_sigma_m=SIGMA_M,
    )  # fmt: skip
    assert est.corrections == [(100.0, expected)]
    assert est.failed == 0
    assert est.estimate() == expected.as_estimate(100.0)
    assert est.estimate().offset == pytest.approx(TRUE_C, abs=1e-9)
    assert np.all(np.isfinite(est.estimate().cov))


def test_two_point_later_solves_use_the_previous_correction_as_prior() -> None:
    # Third TP at (100, 150): the farthest window TP from it is the first, (100, 0).
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    r = feed(est, EAST_LEG, [0.0, 100.0, 150.0], perturb=[0.3, -0.2, 0.4])
    assert [t for t, _ in est.corrections] == [100.0, 150.0]
    first = est.corrections[0][1]
    expected = two_point_correction(
        (100.0, 0.0), (100.0, 150.0), r[0].range_m, r[2].range_m, depth1_m=DZ, depth2_m=DZ,
        prior=first.vector, range_sigma_m=SIGMA_M,
    )  # fmt: skip
    assert est.corrections[1][1] == expected
    assert est.estimate().offset == pytest.approx(TRUE_C, abs=1.0)  # perturbed ranges: near, not at, the truth


@pytest.mark.parametrize(("min_baseline_m", "solved_at"), [(50.0, [60.0, 90.0, 100.0]), (100.0, [100.0]),
                                                           (101.0, [])])  # fmt: skip
def test_min_baseline_is_honoured(min_baseline_m: float, solved_at: list[float]) -> None:
    est = ClosedFormEstimator(ClosedFormConfig(min_baseline_m=min_baseline_m, prior=PRIOR))
    # TPs 0, 30, 60, 90 and 100 m east of the first: the longest baseline is to the first.
    feed(est, EAST_LEG, [0.0, 30.0, 60.0, 90.0, 100.0])
    assert [t for t, _ in est.corrections] == solved_at
    assert est.failed == 0
    for _, c in est.corrections:
        assert c.vector == pytest.approx(TRUE_C, abs=1e-9)
    # Idle only while the baseline is short: then it says how short (the TPs reach 100 m apart).
    expected = None if solved_at else "the baseline never reached min_baseline_m=101 m (longest 100.0 m)"
    assert est.idle_reason() == expected


def test_idle_reasons_name_what_the_geometry_lacked() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    assert est.idle_reason() == "no range between the pair was ready (the FV's DR never reached a range's time)"
    multi = ClosedFormEstimator(ClosedFormConfig(method="multi-point", window_s=50.0, prior=PRIOR))
    feed(multi, L_PATH, [0.0, 100.0, 200.0])  # 100 s apart: a 50 s window holds one at a time
    assert multi.idle_reason() == "the 50 s window never held 3 ranges (at most 1)"
    collinear = ClosedFormEstimator(ClosedFormConfig(method="multi-point", prior=PRIOR))
    feed(collinear, EAST_LEG, [0.0, 30.0, 60.0, 90.0])
    assert collinear.idle_reason() == "the geometry refused every one of its 2 solves (collinear or tangent TPs)"


@pytest.mark.parametrize(("window_s", "tp1_time"), [(600.0, 0.0), (70.0, 40.0), (60.0, 40.0), (50.0, None)])
def test_window_forgets_old_ranges(window_s: float, tp1_time: float | None) -> None:
    est = ClosedFormEstimator(ClosedFormConfig(window_s=window_s, prior=PRIOR))
    perturb = [0.3, -0.4, 0.2]  # noisy ranges, so the TP pair shows in the answer
    r = feed(est, EAST_LEG, [0.0, 40.0, 100.0], perturb=perturb)
    if tp1_time is None:
        # Only the newest range is left (40 s is 60 s old), and no baseline from it to itself.
        assert est.corrections == []
        assert est.fix_time() is None
        return
    # The planner counts the correction's drift from its oldest TP (DatesItsFix).
    assert est.fix_time() == tp1_time
    k = [0.0, 40.0, 100.0].index(tp1_time)
    expected = two_point_correction(
        (100.0, tp1_time), (100.0, 100.0), r[k].range_m, r[2].range_m, depth1_m=DZ, depth2_m=DZ,
        prior=(0.0, 0.0), range_sigma_m=SIGMA_M,
    )  # fmt: skip
    assert est.corrections == [(100.0, expected)]


L_PATH = [(0.0, 100.0, 0.0), (100.0, 100.0, 100.0), (200.0, 200.0, 100.0)]


def test_multi_point_needs_three_ranges() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(method="multi-point", prior=PRIOR))
    r = feed(est, L_PATH, [0.0, 100.0], perturb=[0.2, -0.3])
    assert est.corrections == []
    assert est.failed == 0
    est.add(RangeMeasurement(200.0, "fv", "lv", math.hypot(math.hypot(198.0, 103.0), DZ) + 0.1, SIGMA_M))
    expected = multi_point_correction(
        [(100.0, 0.0), (100.0, 100.0), (200.0, 100.0)], [r[0].range_m, r[1].range_m, est.inputs.ranges[-1].range_m],
        depths_m=[DZ, DZ, DZ], range_sigma_m=SIGMA_M,
    )  # fmt: skip
    assert est.corrections == [(200.0, expected)]
    assert est.estimate().offset == pytest.approx(TRUE_C, abs=1.0)


def test_multi_point_exact_ranges_give_the_truth() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(method="multi-point", prior=PRIOR))
    feed(est, L_PATH, [0.0, 50.0, 100.0, 150.0, 200.0])
    # The first three TPs lie on the east leg: refused; the corner makes the window two-dimensional.
    assert est.failed == 1
    assert [t for t, _ in est.corrections] == [150.0, 200.0]
    assert est.estimate().offset == pytest.approx(TRUE_C, abs=1e-9)


def test_collinear_tps_are_counted_not_raised(caplog: pytest.LogCaptureFixture) -> None:
    est = ClosedFormEstimator(ClosedFormConfig(method="multi-point", prior=PRIOR))
    with caplog.at_level(logging.DEBUG, logger="coopnav.estimators.closed_form"):
        feed(est, EAST_LEG, [0.0, 30.0, 60.0, 90.0])  # all on the line north = 100
    assert est.corrections == []
    assert est.failed == 2  # the third and the fourth range
    assert sum("refused" in rec.getMessage() for rec in caplog.records) == 2
    est.add(NavSample(250.0, "fv", 150.0, 200.0, FV_DEPTH, 0.0, 0.0))  # now turn off the line
    est.add(RangeMeasurement(250.0, "fv", "lv", math.hypot(math.hypot(148.0, 203.0), DZ), SIGMA_M))
    assert est.failed == 2
    assert [t for t, _ in est.corrections] == [250.0]
    assert est.estimate().offset == pytest.approx(TRUE_C, abs=1e-9)


def prior_variance(fv_distance_m: float, lv_distance_m: float = 0.0) -> float:
    """``prior_estimate``'s per-axis variance written out: origins plus bias and scale times distance."""
    per_m2 = math.radians(PRIOR.compass_bias_sigma_deg) ** 2 + PRIOR.scale_error_sigma**2
    return 2.0 * PRIOR.origin_sigma_m**2 + PRIOR.offset_sigma_m**2 + (fv_distance_m**2 + lv_distance_m**2) * per_m2


def test_estimate_before_any_correction_is_zero_with_the_prior() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    assert est.estimate() == RelativeEstimate(0.0, 0.0, 0.0, (12.0, 0.0, 0.0, 12.0), status="prior")
    feed(est, EAST_LEG, [0.0, 30.0])  # baseline 30 m < 50 m: no correction yet
    assert est.corrections == []
    now = est.estimate()
    assert now.t == 200.0  # the FV's newest DR
    assert (now.offset_north, now.offset_east, now.status) == (0.0, 0.0, "prior")
    var = prior_variance(200.0)
    assert now.covariance == pytest.approx((var, 0.0, 0.0, var), rel=1e-12)
    then = est.estimate(50.0)
    assert then.t == 50.0
    assert then.covariance[0] == pytest.approx(prior_variance(50.0), rel=1e-12)
    assert then.covariance[0] < now.covariance[0]


def test_estimate_at_a_time_uses_the_latest_correction_before_it() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    feed(est, EAST_LEG, [0.0, 60.0, 90.0], perturb=[0.3, -0.3, 0.5])
    (t1, c1), (t2, c2) = est.corrections
    assert (t1, t2) == (60.0, 90.0)
    assert c1.vector != pytest.approx(c2.vector, abs=1e-6)
    assert est.estimate(75.0) == c1.as_estimate(75.0)
    assert est.estimate(90.0) == c2.as_estimate(90.0)
    assert est.estimate() == c2.as_estimate(90.0)
    before = est.estimate(59.0)
    assert (before.offset_north, before.offset_east) == (0.0, 0.0)
    assert before.covariance[0] == pytest.approx(prior_variance(59.0), rel=1e-12)


def test_tangent_circles_keep_the_number_with_the_prior_covariance() -> None:
    # TPs (100, 0) and (100, 100), horizontal ranges 40 and 60: the circles touch at (100, 40).
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    msgs: list[Message] = [
        NavSample(0.0, "lv", 0.0, 0.0, LV_DEPTH, 0.0, 0.0),
        NavSample(0.0, "fv", 100.0, 0.0, LV_DEPTH, math.pi / 2, 1.0),
        NavSample(100.0, "fv", 100.0, 100.0, LV_DEPTH, math.pi / 2, 1.0),
        RangeMeasurement(0.0, "fv", "lv", 40.0, SIGMA_M),
        RangeMeasurement(100.0, "fv", "lv", 60.0, SIGMA_M),
    ]
    for m in msgs:
        est.add(m)
    (_, c), = est.corrections  # fmt: skip
    assert not all(map(math.isfinite, c.covariance))
    out = est.estimate()
    assert out.offset == pytest.approx((100.0, 40.0), abs=1e-9)
    var = prior_variance(100.0)
    assert out.covariance == pytest.approx((var, 0.0, 0.0, var), rel=1e-12)


def test_ranges_wait_for_the_fv_dr() -> None:
    est = ClosedFormEstimator(ClosedFormConfig(prior=PRIOR))
    est.add(RangeMeasurement(100.0, "fv", "lv", math.hypot(math.hypot(98.0, 103.0), DZ), SIGMA_M))
    est.add(RangeMeasurement(0.0, "fv", "lv", math.hypot(math.hypot(98.0, 3.0), DZ), SIGMA_M))
    est.add(NavSample(0.0, "lv", 0.0, 0.0, LV_DEPTH, 0.0, 0.0))
    est.add(NavSample(0.0, "fv", 100.0, 0.0, FV_DEPTH, math.pi / 2, 1.0))
    assert est.corrections == []  # the range at t=0 is in the window, the one at 100 still pending
    est.add(NavSample(100.0, "fv", 100.0, 100.0, FV_DEPTH, math.pi / 2, 1.0))
    assert [t for t, _ in est.corrections] == [100.0]
    assert est.estimate().offset == pytest.approx(TRUE_C, abs=1e-9)


@pytest.mark.parametrize(("kwargs", "field"), [({"window_s": 0.0}, "window_s"), ({"window_s": math.nan}, "window_s"),
                                               ({"min_baseline_m": -1.0}, "min_baseline_m")])  # fmt: skip
def test_config_validation(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        ClosedFormConfig(**kwargs)  # type: ignore[arg-type]

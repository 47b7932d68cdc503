"""The EKF's gauge floor on robustness cases (issue 12's honest covariance): two whole 40 min logs.

Each case is one the committed ``--stride 3`` subset flew, its drift drawn from the prior. The
error lies along the range ring (the common turn of both tracks, the drift model's gauge), which
the filter's own covariance had claimed known to a metre or so.
"""

from __future__ import annotations

from benchmarks import estimators_bench, robustness_bench, robustness_cases
from coopnav.consistency import ellipse_quantile, nees
from coopnav.estimators import registry
from coopnav.messages import RelativeEstimate

#: "Within 3 sigma" of a 2-D error: chi-square(2) at 0.999.
CHI2_2_999 = ellipse_quantile(0.999)


def final_estimate(group: str, offset_m: float, bearing_deg: float) -> tuple[RelativeEstimate, float]:
    """The EKF's last estimate on one case of the benchmark, and its NEES."""
    spec = next(s for s in robustness_cases.specs()
                if (s.group, s.offset_m, s.bearing_deg) == (group, offset_m, bearing_deg))  # fmt: skip
    case = robustness_cases.build(spec).case
    estimates = estimators_bench.run_estimator(registry.make_estimator("ekf", estimators_bench.PAIR), case)
    return estimates[-1], nees(estimates[-1], case.truth[-1])


def test_a_turning_case_ends_within_3_sigma() -> None:
    # Compass biases 7.2 and 1.5 deg: 17.3 m off along the ring at the end, where the filter's own
    # covariance claimed 4.9 m and a NEES of 453; the prior knows the common turn to 2.1 deg.
    est, value = final_estimate("turning", 20.0, 270.0)
    assert value < CHI2_2_999, (est.status, est.cov)


def test_a_straight_run_stays_flagged_or_covered() -> None:
    # The mirror-prone straight run: the floor widens the covariance along the ring but must not clear
    # the ambiguous flag the filter's own covariance earns (it did once: NEES 21.9, status "ok").
    est, value = final_estimate("straight", 100.0, 90.0)
    assert est.status == "ambiguous" or value <= ellipse_quantile(robustness_bench.HONEST_P), (est.status, value)

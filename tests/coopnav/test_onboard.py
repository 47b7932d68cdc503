"""Tests for coopnav.onboard: the estimator by registry name, the refresh cadence, Eq. 27's odometer."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import pytest
from toy_estimator import BUILT, OFFSET, ToyConfig, ToyEstimator, build

from coopnav.errors import ConfigError, MessageError
from coopnav.estimators import registry
from coopnav.estimators.closed_form import ClosedFormConfig
from coopnav.estimators.ekf import EkfConfig
from coopnav.estimators.protocol import Pair
from coopnav.estimators.registry import EstimatorSpec
from coopnav.messages import Message, NavSample, RangeMeasurement, RelativeEstimate, StatusReport, StatusRequest
from coopnav.onboard import OnboardConfig, OnboardController, onboard_estimators
from coopnav.planner import FtlConfig, FtlFollowerConfig


@pytest.fixture
def toys() -> Iterator[None]:
    """``toy`` (holds its covariance: Eq. 27 between fixes), ``toy-drift`` (drift in its covariance), ``toy-batch``."""
    specs = [
        EstimatorSpec("toy", "a constant correction", ToyConfig, build, drift_in_covariance=False),
        EstimatorSpec("toy-drift", "the same, its covariance carrying the drift", ToyConfig, build),
        EstimatorSpec("toy-batch", "the same, offline", ToyConfig, build, offline_only=True),
    ]
    for spec in specs:
        registry.register(spec)
    BUILT.clear()
    yield
    for spec in specs:
        registry.unregister(spec.name)


def nav(t: float) -> NavSample:
    """The FV going north at 1 m/s from the origin."""
    return NavSample(t=t, vehicle="fv", north=t, east=0.0, depth=10.0, heading=0.0, speed=1.0)


def report(t: float, north: float) -> StatusReport:
    """The LV heading north on a long leg to (300, 0)."""
    return StatusReport(t_sent=t, t_received=t, vehicle="lv", north=north, east=0.0, depth=5.0, course=0.0,
                        speed=1.5, current_wp=(300.0, 0.0), next_wp=(300.0, 300.0))  # fmt: skip


def ranged(t: float) -> RangeMeasurement:
    return RangeMeasurement(t=t, src="fv", dst="lv", range_m=50.0, sigma_m=1.0)


#: Reports at t = 1, 5, 8 (the LV at 50, 54, 57 m north: its odometer 4 m by t = 5, 7 m by t = 8)
#: and one range at t = 6.
INBOX: dict[float, Sequence[Message]] = {1.0: [report(1.0, 50.0)], 5.0: [report(5.0, 54.0)], 6.0: [ranged(6.0)],
                                         8.0: [report(8.0, 57.0)]}  # fmt: skip


def fly(ctl: OnboardController, until: int, inbox: dict[float, Sequence[Message]] = INBOX) -> dict[float, bool]:
    """Step once a second from t = 0; whether each step refreshed the correction."""
    refreshed = {}
    for t in map(float, range(until + 1)):
        ctl.step(t, nav(t), inbox.get(t, ()))
        refreshed[t] = ctl.refreshed
    return refreshed


def test_a_toy_estimator_from_the_registry_corrects_the_carrot(toys: None) -> None:
    ctl = OnboardController(OnboardConfig(estimator="toy"))
    (toy,) = BUILT
    assert toy.config.pair == Pair(fv="fv", lv="lv")
    fly(ctl, 8)
    action = ctl.step(9.0, nav(9.0))
    assert ctl.correction == RelativeEstimate(6.0, *OFFSET, (0.0, 0.0, 0.0, 0.0))  # the range's refresh
    # Since the fix at t = 6 both moved 3 m: Eq. 27 at 3 %DT each is 0.18 m beyond d_min = 8 m, astern
    # of the corrected waypoint (302, -3).
    assert ctl.distances_m == (3.0, 3.0)
    assert action.state == "follow"
    assert action.waypoint == pytest.approx((302.0 - 8.18, -3.0), abs=1e-9)


def test_every_message_of_the_pair_reaches_the_estimator_and_nothing_else(toys: None) -> None:
    ctl = OnboardController(OnboardConfig(estimator="toy"))
    other = StatusReport(t_sent=0.0, t_received=0.0, vehicle="auv9", north=0.0, east=0.0, depth=0.0, course=0.0,
                         speed=0.0, current_wp=None, next_wp=None)  # fmt: skip
    request = StatusRequest(t_sent=0.0, t_received=0.0, src="lv", dst="fv")
    inbox: list[Message] = [
        request,
        other,
        RangeMeasurement(0.0, "lv", "auv9", 5.0, 1.0),
        report(0.0, 50.0),
        ranged(0.0),
    ]
    ctl.step(0.0, nav(0.0), inbox)
    assert BUILT[0].added == [nav(0.0), report(0.0, 50.0), ranged(0.0)]


def test_the_estimate_is_refreshed_every_refresh_s_and_at_every_range(toys: None) -> None:
    ctl = OnboardController(OnboardConfig(estimator="toy", refresh_s=4.0))
    refreshed = fly(ctl, 12)
    assert BUILT[0].asked == [0.0, 4.0, 6.0, 10.0]
    assert [t for t, r in refreshed.items() if r] == [0.0, 4.0, 6.0, 10.0]


def test_eq27_distances_run_from_the_last_fix_unless_the_covariance_carries_the_drift(toys: None) -> None:
    held = OnboardController(OnboardConfig(estimator="toy"))
    drift = OnboardController(OnboardConfig(estimator="toy-drift"))
    none = OnboardController(OnboardConfig(estimator=None))
    for ctl in (held, drift, none):
        fly(ctl, 5)
    assert (held.distances_m, drift.distances_m, none.distances_m) == ((4.0, 5.0), (0.0, 0.0), (4.0, 5.0))
    for ctl in (held, drift, none):
        for t in (6.0, 7.0, 8.0, 9.0):
            ctl.step(t, nav(t), INBOX.get(t, ()))
    # The range at t = 6 was a fix for the toy: the LV's reports moved 3 m since, the FV 3 m.
    assert (held.distances_m, drift.distances_m, none.distances_m) == ((3.0, 3.0), (0.0, 0.0), (7.0, 9.0))
    assert none.correction is None
    assert not none.refreshed


class DatedToy(ToyEstimator):
    """The toy, its correction resting on a range taken at :data:`DATED_FIX_T` (the closed form's oldest TP)."""

    def fix_time(self) -> float | None:
        return DATED_FIX_T if self.ranges_used else None


DATED_FIX_T = 2.0


def test_eq27_distances_of_a_dated_correction_run_from_its_oldest_range(toys: None) -> None:
    def dated(config: ToyConfig) -> ToyEstimator:
        BUILT.append(DatedToy(config))
        return BUILT[-1]

    registry.register(EstimatorSpec("toy-dated", "the toy dating its fix", ToyConfig, dated,
                                    drift_in_covariance=False))  # fmt: skip
    try:
        ctl = OnboardController(OnboardConfig(estimator="toy-dated"))
        fly(ctl, 5)
        assert ctl.distances_m == (4.0, 5.0)  # no correction yet: from the start, as without dating
        for t in (6.0, 7.0, 8.0, 9.0):
            ctl.step(t, nav(t), INBOX.get(t, ()))
    finally:
        registry.unregister("toy-dated")
    # The range at t = 6 solved a correction from a range of t = 2: since then the FV moved 7 m, and
    # the LV's reports 7 m (its last report before t = 2 was at t = 1, 50 m north; now 57 m).
    assert ctl.distances_m == (7.0, 7.0)


def test_an_offline_estimator_is_refused(toys: None) -> None:
    assert "toy-batch" not in onboard_estimators()
    assert {"toy", "toy-drift", "fg-isam2", "ekf", "closed-form"} <= set(onboard_estimators())
    with pytest.raises(ConfigError, match=r"^estimator='toy-batch' only runs offline \(a batch solve per estimate\)"):
        OnboardConfig(estimator="toy-batch")
    with pytest.raises(ConfigError, match=r"^estimator='fg-batch' only runs offline"):
        OnboardConfig(estimator="fg-batch")


def test_the_estimator_config_goes_through_the_registry() -> None:
    ctl = OnboardController(OnboardConfig(vehicle="auv2", leader="auv1", estimator="closed-form",
                                          estimator_config=ClosedFormConfig(min_baseline_m=20.0)))  # fmt: skip
    est = ctl.estimator
    assert est is not None
    config = getattr(est, "config")  # noqa: B009 - the protocol has no config; this one does
    assert config == ClosedFormConfig(pair=Pair(fv="auv2", lv="auv1"), min_baseline_m=20.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"estimator": "kalman"}, r"^estimator='kalman' is unknown; choose one of 'closed-form', 'ekf', "),
        (
            {"estimator": "ekf", "estimator_config": ClosedFormConfig()},
            r"^estimator_config is a ClosedFormConfig; estimator 'ekf' takes a EkfConfig$",
        ),
        ({"estimator": None, "estimator_config": EkfConfig()}, r"^estimator_config=.* is given with no estimator"),
        ({"vehicle": "lv"}, r"^vehicle='lv', leader='lv': name two different vehicles$"),
        ({"leader": ""}, r"^vehicle='fv', leader='': name two different vehicles$"),
        ({"follower": FtlConfig()}, r"^follower=FtlConfig\(.*\) is not an FtlFollowerConfig"),
        ({"refresh_s": 0.0}, r"^refresh_s=0\.0 s must be > 0"),
    ],
)
def test_config_errors(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        OnboardConfig(**kwargs)  # type: ignore[arg-type]


def test_a_refused_tick_leaves_the_estimator_untouched(toys: None) -> None:
    ctl = OnboardController(OnboardConfig(estimator="toy", follower=FtlFollowerConfig()))
    ctl.step(5.0, nav(5.0))
    with pytest.raises(MessageError, match=r"^step time t=4\.0 is not finite or precedes the last step t=5\.0$"):
        ctl.step(4.0, nav(4.0), [ranged(4.0)])
    other = NavSample(t=6.0, vehicle="lv", north=0.0, east=0.0, depth=0.0, heading=0.0, speed=0.0)
    with pytest.raises(MessageError, match=r"^NavSample\.vehicle='lv' is not this vehicle 'fv'$"):
        ctl.step(6.0, other)
    assert BUILT[0].added == [nav(5.0)]

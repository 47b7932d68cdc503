"""A no-op is a no-op: an estimator that made no correction shows 0 corrections, a reason, and no score.

The log: both vehicles wander inside a 10 m arena for 10 min (truth = DR, but
the LV's DR 1 m north of its truth), with an exact range every 10 s. The TPs
``d = FV DR - LV DR`` then never lie 50 m apart, so the closed form never
solves; its estimates are the prior's zero, whose errors are DR's 1 m.
"""

from __future__ import annotations

import logging
import math

import pytest

from coopnav.estimators import registry
from coopnav.estimators.protocol import GENERIC_IDLE_REASON, Pair, idle_reason
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement, RelativeEstimate
from coopnav.pipeline.replay import replay_log

DURATION_S = 600
RANGE_EVERY_S = 10
N_RANGES = DURATION_S // RANGE_EVERY_S
LV_DR_NORTH_M = 1.0  # LV DR minus LV truth


def tiny_arena() -> list[Message]:
    """Both vehicles inside 10 m x 10 m for 10 min, 1 Hz, an exact range every 10 s."""
    out: list[Message] = []
    for i in range(DURATION_S + 1):
        t = float(i)
        lv = (5.0 * math.sin(t / 60.0), 5.0 * math.cos(t / 45.0))
        fv = (4.0 * math.cos(t / 50.0), 4.0 * math.sin(t / 70.0))
        out += [GroundTruth(t, "lv", *lv, 0.0, 0.0), GroundTruth(t, "fv", *fv, 0.0, 0.0),
                NavSample(t, "lv", lv[0] + LV_DR_NORTH_M, lv[1], 0.0, 0.0, 0.1),
                NavSample(t, "fv", *fv, 0.0, 0.0, 0.1)]  # fmt: skip
        if i % RANGE_EVERY_S == 0 and i:
            out.append(RangeMeasurement(t, "fv", "lv", math.dist(lv, fv), 0.1))
    return out


ARENA = tiny_arena()


def test_the_closed_form_in_a_10_m_arena_makes_no_correction_and_says_why(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="coopnav.pipeline.replay"):
        r = replay_log(ARENA, "closed-form", Pair())
    assert len(r.estimates) == N_RANGES
    assert {e.status for e in r.estimates} == {"prior"}
    assert (r.corrections, r.ranges_used) == (0, 0)
    # d = FV DR - LV DR has each coordinate within 4 + 5 m (+ 1 m of LV DR offset, the same in every d),
    # so two TPs lie at most 2 x hypot(9, 9) = 25.5 m apart (measured: 23.5 m), short of 50 m.
    assert r.reason is not None
    assert r.reason.startswith("the baseline never reached min_baseline_m=50 m (longest ")
    longest = float(r.reason.split("longest ")[1].split(" m)")[0])
    assert 0.0 < longest < 2.0 * math.hypot(5.0 + 4.0, 5.0 + 4.0)
    summary = r.summary()
    assert summary["corrections"] == 0
    assert summary["reason"] == r.reason
    # No statistics: they would be DR's error (1 m everywhere) scored as the closed form's.
    assert not {"rmse_m", "median_m", "max_m", "final_m", "track_rmse_m", "track_max_m"} & set(summary)
    assert r.correction is not None
    assert r.correction.stats is not None
    assert r.correction.stats.rmse == pytest.approx(LV_DR_NORTH_M, rel=1e-12)  # which is why they are left out
    warnings = [rec.getMessage() for rec in caplog.records if rec.levelno == logging.WARNING]
    assert warnings == [f"closed-form made no correction in {N_RANGES} estimates: {r.reason}"]


def test_an_estimator_that_corrects_in_the_arena_is_scored_as_before() -> None:
    r = replay_log(ARENA, "fg-batch", Pair())
    assert (r.corrections, r.reason) == (N_RANGES, None)
    summary = r.summary()
    assert "reason" not in summary
    assert float(summary["rmse_m"]) < 0.1  # measured 0.025 m: ranges fix the 1 m offset
    assert summary["corrections"] == N_RANGES


class Mute:
    """The protocol and nothing else: no ``idle_reason``."""

    smoothed = False
    ranges_used = 0

    def add(self, msg: Message) -> bool:
        return False

    def estimate(self, t: float | None = None) -> RelativeEstimate:
        return RelativeEstimate(t or 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 1.0), status="prior")

    def finalize(self) -> None:
        """Nothing to finish."""


def test_an_estimator_that_does_not_explain_gets_the_generic_reason() -> None:
    assert idle_reason(Mute()) == GENERIC_IDLE_REASON
    closed = registry.make_estimator("closed-form", Pair())
    assert idle_reason(closed).startswith("no range between the pair was ready")

"""Tests for DrTrack's remembered answers: a track edited in every way answers as a fresh one.

:meth:`DrTrack.at` remembers its last answers; they must follow appends (a
dead-reckoned answer becomes an interpolated one), out-of-order samples,
duplicates and forgetting. The reference is a track built afresh from the poses
kept (nothing remembered), with the path summed leg by leg as the distance is
defined: the same arithmetic, so the same floats.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from coopnav.estimators.track import DrPose, DrTrack


def fresh(track: DrTrack) -> DrTrack:
    out = DrTrack(track.vehicle)
    for p in track.poses:
        out.add(p)
    return out


def summed_path(track: DrTrack, t0: float, t1: float) -> float:
    """The definition: through at(t0), every sample strictly between, at(t1), one leg at a time."""
    inside = [p for p in track.poses if t0 < p.t < t1]
    points = [track.at(t0), *inside, track.at(t1)]
    return sum(math.hypot(b.north - a.north, b.east - a.east) for a, b in itertools.pairwise(points))


def random_pose(rng: np.random.Generator, t: float) -> DrPose:
    n, e = rng.normal(0.0, 50.0, 2)
    return DrPose(t, float(n), float(e), float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0, 2)), 5.0)


def test_edited_track_answers_as_a_fresh_one() -> None:
    rng = np.random.default_rng(15)
    track = DrTrack("fv")
    t = 0.0
    for step in range(600):
        op = rng.choice(["append", "older", "duplicate", "forget"], p=[0.8, 0.1, 0.05, 0.05])
        times = [p.t for p in track.poses]
        if op == "append" or len(times) < 3:
            t += float(rng.uniform(0.5, 1.5))
            track.add(random_pose(rng, t))
        elif op == "older":
            track.add(random_pose(rng, float(rng.uniform(times[0] - 1.0, times[-1]))))
        elif op == "duplicate":
            track.add(random_pose(rng, float(rng.choice(times))))
        else:
            track.forget_before(float(rng.uniform(times[0], times[-1])))
        ref, times = fresh(track), [p.t for p in track.poses]
        # Queries at samples, between them, before the first and past the last (dead reckoned), some repeated.
        asks = [float(rng.uniform(times[0] - 2.0, times[-1] + 2.0)) for _ in range(3)] + [times[-1], times[0]]
        for a, b in itertools.pairwise(sorted(asks)):
            assert track.at(a) == ref.at(a), f"step {step} ({op}): at({a})"
            assert track.distance_between(a, b) == summed_path(ref, a, b), f"step {step} ({op}): distance"


def test_a_dead_reckoned_answer_is_not_kept_once_the_next_sample_is_in() -> None:
    track = DrTrack("fv")
    track.add(DrPose(0.0, 0.0, 0.0, 0.0, 1.0, 5.0))  # north at 1 m/s
    assert track.at(10.0).north == pytest.approx(10.0, abs=1e-12)
    assert track.distance_between(0.0, 10.0) == pytest.approx(10.0, abs=1e-12)
    # The vehicle went east instead: at 10 s it is interpolated between the samples now.
    track.add(DrPose(20.0, 0.0, 20.0, math.pi / 2, 1.0, 5.0))
    assert (track.at(10.0).north, track.at(10.0).east) == pytest.approx((0.0, 10.0), abs=1e-12)
    assert track.distance_between(0.0, 10.0) == pytest.approx(10.0, abs=1e-12)
    assert track.distance_between(0.0, 20.0) == pytest.approx(20.0, abs=1e-12)


def test_an_older_sample_changes_the_path_after_it() -> None:
    track = DrTrack("fv")
    for t, n in ((0.0, 0.0), (10.0, 10.0), (20.0, 20.0)):
        track.add(DrPose(t, n, 0.0, 0.0, 1.0, 5.0))
    assert track.distance_between(0.0, 20.0) == pytest.approx(20.0, abs=1e-12)
    assert track.at(15.0).east == 0.0
    # A detour east at 15 s, arriving late: 2 * hypot(5, 5) in place of the straight 10 m.
    track.add(DrPose(15.0, 15.0, 5.0, 0.0, 1.0, 5.0))
    assert track.at(15.0).east == 5.0
    assert track.distance_between(0.0, 20.0) == pytest.approx(10.0 + 2 * math.hypot(5.0, 5.0), abs=1e-12)

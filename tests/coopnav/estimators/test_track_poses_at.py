"""DrTrack.poses_at gives DrTrack.at's pose at every time: inside, at samples, outside, after a plan."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coopnav.estimators.track import DrPose, DrTrack

#: Headings near +-pi so the interpolation wraps; a plan on one pose.
_ROUTE = ((120.0, 40.0), (130.0, -60.0))


def _track(rng: np.random.Generator, planned: int | None) -> DrTrack:
    track = DrTrack("auv1")
    t = np.cumsum(rng.uniform(0.2, 1.5, 40))
    heading = np.remainder(math.pi + rng.normal(0.0, 0.4, t.size) + math.pi, math.tau) - math.pi
    north, east = np.cumsum(rng.normal(0.0, 2.0, (2, t.size)), axis=1)
    for k in range(t.size):
        route = _ROUTE if k == planned else ()
        track.add(DrPose(float(t[k]), float(north[k]), float(east[k]), float(heading[k]), 1.5, 10.0 + k, route))
    return track


@pytest.mark.parametrize("planned", [None, 17])
def test_poses_at_is_the_tracks_own_pose_at_every_time(planned: int | None) -> None:
    rng = np.random.default_rng(4)
    track = _track(rng, planned)
    samples = np.array([p.t for p in track.poses])
    # Before the first sample, at every sample, between them, and past the last.
    times = np.concatenate([[samples[0] - 3.0], samples, rng.uniform(samples[0], samples[-1], 200),
                            [samples[-1] + 4.0]])  # fmt: skip
    got = track.poses_at(times)
    want = np.array([(p.north, p.east, p.heading) for p in map(track.at, times.tolist())])
    # The same float operations in the same order: equal, not merely close.
    np.testing.assert_array_equal(got, want)
    assert got.shape == (times.size, 3)


def test_poses_at_refuses_an_empty_track() -> None:
    with pytest.raises(ValueError, match="auv9: no DR samples yet"):
        DrTrack("auv9").poses_at([0.0])

"""The ``--lv``/``--fv`` suggestion: the end of a pair that initiated its ranges is the follower."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from coopnav.cli.pair_check import link_followers, pair_flags, range_links
from coopnav.io.log import MissionLog
from coopnav.io.report import ReadReport
from coopnav.messages import Message, NavSample, RangeMeasurement

SIGMA_M = 0.5


def log_of(ranges: list[tuple[str, str]], vehicles: tuple[str, ...] = ("a", "b", "c")) -> MissionLog:
    records: list[Message] = [NavSample(0.0, v, 0.0, 0.0, 0.0, 0.0, 1.0) for v in vehicles]
    records += [RangeMeasurement(1.0 + k, src, dst, 10.0, SIGMA_M) for k, (src, dst) in enumerate(ranges)]
    return MissionLog(Path("made.bag"), {}, tuple(records), None, ReadReport())


@pytest.mark.parametrize(
    ("ranges", "follower"),
    [
        ([("a", "b")] * 3 + [("b", "a")], "a"),
        ([("b", "a")] * 2 + [("a", "b")], "b"),
        ([("a", "b"), ("b", "a")], "b"),  # a tie takes the pair's second name
    ],
)
def test_the_end_that_initiated_most_ranges_is_the_follower(ranges: list[tuple[str, str]], follower: str) -> None:
    assert link_followers(log_of(ranges)) == {("a", "b"): follower}


def test_the_suggestion_puts_the_initiator_as_follower_and_keeps_given_flags() -> None:
    log = log_of([("c", "a")] * 4 + [("b", "a")] * 2)
    links, followers = range_links(log), link_followers(log)
    assert links == Counter({("a", "c"): 4, ("a", "b"): 2})
    assert pair_flags(links, followers, ["a", "b", "c"]) == "--lv a --fv c"
    assert pair_flags(links, followers, ["a", "b", "c"], fv="b") == "--lv a"
    # A leader that only the reversed pair fits is still suggested with its partner.
    assert pair_flags(links, followers, ["a", "b", "c"], lv="c") == "--fv a"
    assert pair_flags(Counter(), {}, ["a", "b"]) == "--lv a --fv b"

"""The side-by-side ratio compares the same job: coopnav's scoring against the truth is left out, and shown."""

from __future__ import annotations

import pytest

from benchmarks.speed_compare import _side_rows
from benchmarks.speed_plain import same_job_s


def _side(ours: dict[str, float], plain: dict[str, float]) -> dict[str, object]:
    ratios = {"ratio": same_job_s(ours) / plain["wall_s"], "ratio_with_scoring": ours["wall_s"] / plain["wall_s"]}
    return {"hours": 1.0, "vehicles": 5, "messages": 100, "coopnav": ours, "plain": plain, **ratios}


def test_the_fleet_ratio_leaves_the_scoring_out_and_the_pair_keeps_its_wall() -> None:
    plain = {"wall_s": 4.0, "read_s": 1.0}
    fleet = {"wall_s": 10.0, "read_s": 3.0, "smooth_s": 7.0, "score_s": 2.0}
    pair = {"wall_s": 6.0, "read_s": 2.0, "smooth_s": 4.0}  # no score_s: the whole wall is the job
    assert same_job_s(fleet) == pytest.approx(8.0, rel=0.0, abs=0.0)
    assert same_job_s(pair) == pytest.approx(6.0, rel=0.0, abs=0.0)
    rows = _side_rows({"pair": _side(pair, plain), "fleet": _side(fleet, plain)})
    f, p = rows[1], rows[0]
    assert (f["coopnav_s"], f["ratio"], f["ratio_with_scoring"], f["score_s"]) == (8.0, 2.0, 2.5, 2.0)
    # Graph: after reading, without the scoring; the plain graph is its wall after reading.
    assert (f["coopnav_graph_s"], f["plain_graph_s"], f["graph_ratio"]) == (5.0, 3.0, 5.0 / 3.0)
    assert (p["coopnav_s"], p["ratio"], p["score_s"], p["coopnav_graph_s"]) == (6.0, 1.5, 0.0, 4.0)

"""``coopnav smooth`` on a log where the closed form never corrects: 0 corrections, a reason, no RMSE."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import pytest

from coopnav.cli.main import main
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.messages import GroundTruth, NavSample, RangeMeasurement

N_RANGES = 30


def write_tiny_arena(path: Path) -> None:
    """Both vehicles circling inside a 10 m arena for 5 min, the LV's DR 1 m east of its truth; a range every 10 s."""
    with MissionLogWriter(path, {}) as log:
        for i in range(10 * N_RANGES + 1):
            t = float(i)
            lv = (4.0 * math.cos(t / 40.0), 4.0 * math.sin(t / 40.0))
            fv = (-3.0 * math.sin(t / 30.0), 3.0 * math.cos(t / 30.0))
            for rec in (GroundTruth(t, "lv", *lv, 0.0, 0.0), GroundTruth(t, "fv", *fv, 0.0, 0.0),
                        NavSample(t, "lv", lv[0], lv[1] + 1.0, 0.0, 0.0, 0.1),
                        NavSample(t, "fv", *fv, 0.0, 0.0, 0.1)):  # fmt: skip
                log.write(rec)
            if i % 10 == 0 and i:
                log.write(RangeMeasurement(t, "fv", "lv", math.dist(lv, fv), 0.1))


def test_the_table_and_smooth_json_show_no_correction_and_the_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    log, out = tmp_path / "arena.jsonl", tmp_path / "out"
    write_tiny_arena(log)
    with caplog.at_level(logging.WARNING):
        code = main(["smooth", str(log), "--lv", "lv", "--fv", "fv", "--estimator", "closed-form",
                     "--estimator", "fg-batch", "--out", str(out)])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "smooth.json").read_text())
    closed, graph = summary["estimators"]
    reason = closed["reason"]
    assert reason.startswith("the baseline never reached min_baseline_m=50 m (longest ")
    assert {k: closed[k] for k in ("estimator", "ranges_used", "estimates", "corrections")} == {
        "estimator": "closed-form", "ranges_used": 0, "estimates": N_RANGES, "corrections": 0}  # fmt: skip
    assert "rmse_m" not in closed
    assert (graph["corrections"], "reason" in graph) == (N_RANGES, False)
    assert graph["rmse_m"] < 0.1  # measured 0.03 m: fg-batch does correct here
    # The table: a column per field of either row, '-' where a row has none, the reason last.
    lines = capsys.readouterr().out.splitlines()
    header = lines[0].split()
    assert header[:4] == ["estimator", "ranges_used", "estimates", "corrections"]
    assert header[-1] == "reason"
    closed_row, graph_row = lines[1], lines[2]
    assert closed_row.split()[:4] == ["closed-form", "0", str(N_RANGES), "0"]
    assert closed_row.split()[header.index("rmse_m")] == "-"
    assert closed_row.rstrip().endswith(reason)
    assert graph_row.rstrip().endswith("-")
    # The corrections are written as what they are: the prior's.
    rows = (out / "closed-form" / "corrections.csv").read_text().splitlines()
    assert len(rows) == 1 + N_RANGES
    status = rows[0].split(",").index("status")
    assert all(row.split(",")[status] == "prior" for row in rows[1:])
    assert [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING] == [
        f"closed-form made no correction in {N_RANGES} estimates: {reason}"]  # fmt: skip

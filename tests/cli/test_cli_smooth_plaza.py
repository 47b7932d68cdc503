"""Plaza through the user's path: ``coopnav convert plaza1 X.pyfg``, then ``coopnav smooth X.pyfg --config``.

Issue 13's "Must show": the score of that run is ``plaza.json``'s fg-batch figure
within 1 %, plain and with a range bias per beacon (the ``-scale`` graph takes
minutes on Plaza1, so it is left to ``coopnav bench plaza``); and so is the
bag-and-topic-map export's.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from benchmarks.plaza_bench import config_toml
from coopnav.cli.main import main

COMMITTED = Path(__file__).parents[2] / "benchmarks" / "results" / "plaza.json"
#: Issue 13: "gives the plaza.json figure within 1 %".
WITHIN = 0.01


@pytest.fixture(scope="module")
def plaza1_pyfg(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("export") / "plaza1.pyfg"
    assert main(["convert", "plaza1", str(out)]) == 0
    return out


def _smooth(log: Path, variant: str, root: Path, *more: str) -> dict[str, Any]:
    config = root / f"{variant}.toml"
    config.write_text(config_toml("batch", variant))
    out = root / f"smooth-{variant}"
    assert main(["smooth", str(log), "--config", str(config), "--out", str(out), *more]) == 0
    summary: dict[str, Any] = json.loads((out / "fleet.json").read_text())
    return summary


@pytest.mark.parametrize(("variant", "estimator"), [("plain", "fg-batch"), ("bias", "fg-batch-bias")])
def test_plaza1_pyfg_through_coopnav_smooth_gives_the_benchmark_figure(
    plaza1_pyfg: Path, variant: str, estimator: str, tmp_path: Path
) -> None:
    summary = _smooth(plaza1_pyfg, variant, tmp_path)
    want = json.loads(COMMITTED.read_text())["plaza1"][estimator]
    (score,) = summary["scores"]
    assert score["vehicle"] == "A"
    assert score["samples"] == 9658  # every DR sample (GT time): the start pose and 9657 increments
    assert score["unscored"] == 0
    assert score["raw_rmse_m"] == pytest.approx(want["rmse_m"], rel=WITHIN)
    assert score["raw_max_m"] == pytest.approx(want["max_m"], rel=WITHIN)
    # The frame is the beacons' (the PyFG landmark priors): absolute, and recorded.
    assert sorted(summary["beacons"]) == ["L0", "L1", "L2", "L3"]
    assert all(b["sigma_m"] == 1e-3 for b in summary["beacons"].values())
    assert "surveyed in (absolute)" in summary["gauge"]
    assert summary["estimator"] == "fg-batch"
    assert summary["config"]["ranges"]["sigma_m"] == {"plain": 3.0, "bias": 2.0}[variant]
    assert summary["config"]["ranges"]["bias"] is (variant == "bias")
    assert summary["config"]["robust"] == {"kind": "huber", "k": 1.345}


def test_plaza1_bag_and_topic_map_through_coopnav_smooth_gives_the_benchmark_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "plaza1.bag"
    assert main(["convert", "plaza1", str(bag)]) == 0
    summary = _smooth(bag, "plain", tmp_path, "--topics", str(tmp_path / "plaza1.toml"))
    # The bag reader drops Plaza1's two pairs of disagreeing ranges at one stamp (the PyFG path keeps them).
    assert "rejected 4 messages on /coopnav/ranges (4 conflicting_stamp)" in capsys.readouterr().err
    (score,) = summary["scores"]
    assert score["vehicle"] == "robot"
    want = json.loads(COMMITTED.read_text())["plaza1"]["fg-batch"]
    assert score["raw_rmse_m"] == pytest.approx(want["rmse_m"], rel=WITHIN)
    assert sorted(summary["beacons"]) == ["beacon0", "beacon1", "beacon5", "beacon6"]

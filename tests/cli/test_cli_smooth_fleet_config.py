"""``coopnav smooth --config`` in the fleet view: one graph table sets the fleet graph, recorded in fleet.json."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from coopnav.cli.main import main
from coopnav.datasets import load_plaza
from coopnav.datasets.plaza_export import export_plaza

ROWS = 1500  # Plaza1's first 300 s: the incremental start's 150 ranges and more


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    (path,) = export_plaza(load_plaza("plaza1", max_rows=ROWS), tmp_path_factory.mktemp("log") / "plaza1.pyfg")
    return path


def _run(log: Path, config: str, tmp_path: Path) -> tuple[int, Path]:
    path = tmp_path / "fleet.toml"
    path.write_text(config)
    out = tmp_path / "out"
    return main(["smooth", str(log), "--config", str(path), "--out", str(out)]), out


def test_the_config_sets_the_fleet_graph_and_is_recorded(log: Path, tmp_path: Path) -> None:
    config = """\
[estimator.fg-isam2.solver]
update_every = 25
start_ranges = 150

[estimator.fg-isam2.odometry]
along_sigma_frac = 0.02
cross_sigma_frac = 0.01
heading_walk_deg_per_sqrt_h = 60.0

[estimator.fg-isam2.ranges]
sigma_m = 2.0
bias = true

[estimator.fg-isam2.robust]
kind = "huber"
k = 1.345
"""
    code, out = _run(log, config, tmp_path)
    assert code == 0
    summary = json.loads((out / "fleet.json").read_text())
    assert summary["estimator"] == "fg-isam2"
    cfg = summary["config"]
    assert cfg["solver"]["mode"] == "isam2"  # the name fixes it
    assert (cfg["solver"]["update_every"], cfg["solver"]["start_ranges"]) == (25, 150)
    assert cfg["odometry"]["along_sigma_frac"] == 0.02
    # The file leaves ranges.scale at "auto": with the log's beacons a common scale is estimated too.
    assert cfg["ranges"] == {"sigma_m": 2.0, "bias": True, "bias_sigma_m": 5.0, "scale": "common",
                             "scale_sigma": 0.1, "bias_links": [], "scale_links": []}  # fmt: skip
    assert cfg["robust"] == {"kind": "huber", "k": 1.345}
    # The log's beacons joined the file's settings, at their priors' sigma.
    assert sorted(cfg["beacons"]) == ["L0", "L1", "L2", "L3"]
    assert cfg["beacon_sigma_by_name"] == dict.fromkeys(["L0", "L1", "L2", "L3"], 1e-3)
    # The ranges to the beacons (and their bias) pull the track closer to GT than its DR.
    (score,) = summary["scores"]
    assert score["raw_rmse_m"] < score["dr_rmse_m"]
    # Each link's bias, estimated, is reported with its sigma: the ranges narrow the prior's.
    unknowns = summary["unknowns"]
    ends = sorted(tuple(set(name.split("~")) & set(cfg["beacons"])) for name in unknowns if "~" in name)
    assert ends == [("L0",), ("L1",), ("L2",), ("L3",)], unknowns
    # The common range scale the beacons make observable, narrowed well inside its prior.
    assert unknowns["range_scale"]["sigma"] < cfg["ranges"]["scale_sigma"] / 2.0
    for name, u in unknowns.items():
        assert 0.0 < u["sigma"] < cfg["ranges"]["bias_sigma_m"], (name, u)
        assert math.isfinite(u["value"])


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ("[estimator.fg-batch.ranges]\nsigma_m = 2.0\n[estimator.fg-isam2.ranges]\nsigma_m = 2.0\n",
         r"the fleet view runs one factor graph, and the file has tables fg-batch, fg-isam2; keep one"),
        ("[estimator.ekf.gate]\nprobability = 0.99\n",
         r"\[estimator.ekf\] is not a factor graph, and the fleet view runs one; give \[estimator.NAME\] of fg-batch"),
        ("[estimator.fg-batch.ranges]\nsigma = 2.0\n", r"estimator.fg-batch.ranges: unknown key 'sigma'; allowed keys"),
        ("[estimator.fg-batch.solver]\nmode = 'isam2'\n",
         r"estimator.fg-batch.solver.mode: set by the estimator's name 'fg-batch'; remove the key"),
        ("[estimator.fg-batch.beacons]\nL0 = [1.0, 2.0]\n",
         r"beacon 'L0' is placed by both the config and the log; give its position once"),
    ],
)  # fmt: skip
def test_bad_fleet_configs_are_one_line(
    log: Path, config: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out = _run(log, config, tmp_path)
    assert code == 1
    err = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    assert len(err) == 1
    assert re.search(message, err[0]), err[0]
    assert not out.exists()

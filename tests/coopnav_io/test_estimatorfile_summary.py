"""Tests for reading a smooth.json's calibrated graph config as an estimator config file."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.parts import OdometryNoise, SolverConfig
from coopnav.estimators.protocol import Pair
from coopnav.io.estimatorfile import CALIBRATED_FOR, estimator_configs_from_file, estimator_configs_to_toml

PAIR = Pair(fv="fv", lv="lv")
CALIBRATED = GraphConfig(pair=PAIR, odometry_by_vehicle={"lv": OdometryNoise(0.0005, 0.0003, 0.13)},
                         odometry_scale={"lv": 0.0035, "fv": -0.0023}, range_sigma_by_link={"fv~lv": 0.505},
                         calibrate="off")  # fmt: skip


def _summary(tmp_path: Path, calibration: dict[str, object]) -> Path:
    # What smooth_run.write_outputs records: each estimator's config as it ran, and what was calibrated.
    data = {"configs": {"fg-batch": dataclasses.asdict(CALIBRATED),
                        "ekf": {"model": "drift"}}, "calibration": calibration}  # fmt: skip
    path = tmp_path / "smooth.json"
    path.write_text(json.dumps(data))
    return path


def test_a_summary_gives_its_calibrated_config_to_every_graph_estimator(tmp_path: Path) -> None:
    configs = estimator_configs_from_file(_summary(tmp_path, {"fg-batch": {"iterations": 6}}))
    assert tuple(configs) == CALIBRATED_FOR
    for name, cfg in configs.items():
        # The pair and the name's fixed mode come from the run, as with calibrated.toml.
        assert cfg == dataclasses.replace(CALIBRATED, pair=Pair()), name
    # The same values as the calibrated.toml the same run writes.
    toml = tmp_path / "calibrated.toml"
    toml.write_text(estimator_configs_to_toml(dict.fromkeys(CALIBRATED_FOR, CALIBRATED)))
    assert estimator_configs_from_file(toml) == configs
    assert configs["fg-isam2"].solver == SolverConfig()  # the registry sets the mode when it makes it


def test_a_summary_without_a_calibration_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"smooth.json: no estimator in it was calibrated; run coopnav smooth"):
        estimator_configs_from_file(_summary(tmp_path, {}))


def test_other_json_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.json"
    path.write_text("[1, 2]")
    with pytest.raises(ConfigError, match=r"other.json: not a smooth.json \(no 'calibration' and 'configs'\)"):
        estimator_configs_from_file(path)

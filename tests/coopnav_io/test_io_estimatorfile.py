"""Tests for coopnav.io.estimatorfile: estimator settings from TOML, one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.protocol import Pair
from coopnav.io.estimatorfile import estimator_config_from_table, estimator_configs_from_file


def test_a_nested_table_builds_the_named_estimators_config() -> None:
    table = {"prior": {"origin_sigma_m": 100.0}, "beacons": {"b1": [10.0, -5.0]}, "solver": {"lag_s": 30.0}}
    config = estimator_config_from_table("fg-isam2", table, "estimator.fg-isam2")
    assert isinstance(config, GraphConfig)
    assert (config.prior.origin_sigma_m, dict(config.beacons), config.solver.lag_s) == (
        100.0,
        {"b1": (10.0, -5.0)},
        30.0,
    )
    resolved = registry.spec("fg-isam2").resolve(Pair(fv="a", lv="b"), config)
    assert (resolved.solver.mode, resolved.pair, resolved.solver.lag_s) == ("isam2", Pair(fv="a", lv="b"), 30.0)
    assert registry.make_estimator("fg-isam2", Pair(), config).smoothed is False


@pytest.mark.parametrize(
    ("name", "table", "match"),
    [
        (
            "fg-batch",
            {"solver": {"mode": "isam2"}},
            r"^estimator\.fg-batch\.solver\.mode: set by the estimator's name "
            r"'fg-batch'; remove the key$",
        ),
        (
            "ekf",
            {"pair": {"fv": "x"}},
            r"^estimator\.ekf: unknown key 'pair'; allowed keys: adapt_range_noise, drift_walk_per_sqrt_s, gate",
        ),
        ("ekf", {"gate": {"probability": 2.0}}, r"^estimator\.ekf\.gate: probability=2\.0"),
        ("fg-batch", {"beacons": [1.0]}, r"^estimator\.fg-batch\.beacons=\[1\.0\] must be a table$"),
        ("kalman", {}, r"^estimator 'kalman' is unknown; choose from closed-form, ekf"),
    ],
)
def test_table_errors_name_the_key(name: str, table: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        estimator_config_from_table(name, table, f"estimator.{name}")


def test_a_file_gives_a_config_per_estimator(tmp_path: Path) -> None:
    path = tmp_path / "est.toml"
    path.write_text("[estimator.ekf.gate]\nprobability = 0.99\n\n[estimator.fg-batch.ranges]\nsigma_m = 0.1\n")
    configs = estimator_configs_from_file(path)
    assert list(configs) == ["ekf", "fg-batch"]
    assert configs["ekf"].gate.probability == 0.99
    assert configs["fg-batch"].ranges.sigma_m == 0.1


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", r"no \[estimator\.NAME\] table; add one"),
        ("[solver]\nmode = 'batch'\n", r"unknown table 'solver'; an estimator config file has only"),
        ("[estimator\n", r"is not valid TOML"),
    ],
)
def test_file_errors_are_one_line(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "est.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as err:
        estimator_configs_from_file(path)
    assert "\n" not in str(err.value)


def test_a_calibrated_graph_config_round_trips_through_its_toml(tmp_path: Path) -> None:
    from coopnav.estimators.graph import GraphConfig  # noqa: PLC0415
    from coopnav.estimators.parts import OdometryNoise  # noqa: PLC0415
    from coopnav.io.estimatorfile import estimator_configs_to_toml  # noqa: PLC0415

    cfg = GraphConfig(odometry_by_vehicle={"lv": OdometryNoise(0.02, 0.01, 10.0)}, odometry_scale={"lv": 0.05},
                      range_sigma_by_link={"fv~lv": 0.07}, calibrate="off")  # fmt: skip
    path = tmp_path / "calibrated.toml"
    path.write_text(estimator_configs_to_toml({"fg-batch": cfg, "fg-isam2": cfg}))
    back = estimator_configs_from_file(path)
    assert back["fg-batch"] == cfg
    assert back["fg-isam2"] == cfg  # solver.mode is the name's: not written, so its default comes back

"""The fleet view solves one model in every mode: the odometry scales are held as the batch holds them."""

from __future__ import annotations

import pytest

from coopnav.estimators.graph import FleetGraph, GraphConfig
from coopnav.estimators.parts import Mode, SolverConfig
from coopnav.messages import NavSample, RangeMeasurement
from coopnav.pipeline.fleet import fleet_config


@pytest.mark.parametrize("mode", ["batch", "isam2", "fixed-lag"])
def test_every_mode_holds_the_odometry_scales(mode: Mode) -> None:
    base = GraphConfig(solver=SolverConfig(mode=mode), odometry_scale={"a": 0.01})
    assert base.scale_unknown == "auto"  # the incremental default elsewhere: scales as unknowns
    cfg = fleet_config(base=base)
    assert cfg.scale_unknown == "off"
    assert not cfg.scale_in_state
    assert cfg.odometry_scale == {"a": 0.01}  # a calibrated scale is still applied, held
    graph = FleetGraph(cfg)
    for t in range(0, 31):
        for name, east in (("a", 0.0), ("b", 50.0)):
            graph.add(NavSample(float(t), name, 1.5 * t, east, 5.0, 0.0, 1.5))
        if t and t % 5 == 0:
            graph.add(RangeMeasurement(float(t), "a", "b", 50.0, 0.1))
    graph.flush()
    assert graph.ranges_used == 6
    assert graph.core.scale_keys == {}

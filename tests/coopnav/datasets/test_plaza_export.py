"""coopnav.datasets.plaza_export: Plaza as a bag and topic map, or as PyFG; both read back to the same data."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np
import pytest
from tolerances import LIBM_ULPS, float_tolerance

from coopnav.cli.main import main
from coopnav.datasets import PlazaData, load_plaza
from coopnav.datasets.plaza_export import PLAZA_ODOMETRY, PLAZA_PRIOR, ModelEdgeNoise, export_plaza, plaza_graph
from coopnav.errors import ConfigError, OutputError
from coopnav.estimators.graph.factors import MIN_SIGMA_M
from coopnav.io.bags import load_topic_map
from coopnav.io.bags.stamps import from_ns, to_ns
from coopnav.io.formats.pyfg import format_pyfg, parse_pyfg
from coopnav.io.log import read_log
from coopnav.messages import GroundTruth, Message, NavSample, RangeMeasurement

T = TypeVar("T", NavSample, GroundTruth, RangeMeasurement)
ROWS = 400  # Plaza1's first 80 s: DR, truth and ranges to every beacon
#: A heading through an Odometry quaternion: half angle, sin and cos, then atan2 back (3 trig calls, 4 sums).
HEADING_TOL = float_tolerance(scale=2 * math.pi, n_ops=3 * LIBM_ULPS + 4)
#: AcousticRange.range_m is float32: back within half a float32 ulp, a relative 2**-24.
RANGE_REL_TOL = 2.0**-24
SURVEY_SIGMA_M = 0.05


@pytest.fixture(scope="module")
def plaza1() -> PlazaData:
    return load_plaza("plaza1", max_rows=ROWS)


def _of(records: Sequence[Message], cls: type[T]) -> list[T]:
    return sorted((r for r in records if isinstance(r, cls)), key=lambda r: r.t)


@pytest.mark.parametrize("suffix", [".bag", ".mcap"])
def test_bag_and_topic_map_round_trip(plaza1: PlazaData, tmp_path: Path, suffix: str) -> None:
    bag, tmap = export_plaza(plaza1, tmp_path / f"plaza1{suffix}", beacon_sigma_m=SURVEY_SIGMA_M)
    assert tmap == tmp_path / "plaza1.toml"
    log = read_log(bag, load_topic_map(tmap))
    assert log.report.n_rejected == 0
    assert log.topic_map is not None
    assert [(b.name, b.north, b.east, b.depth, b.sigma_m) for b in log.topic_map.beacons] == [
        (name, north, east, None, SURVEY_SIGMA_M) for name, (north, east) in sorted(plaza1.beacons.items())
    ]
    poses: tuple[type[NavSample | GroundTruth], ...] = (NavSample, GroundTruth)
    for cls in poses:
        got: list[NavSample | GroundTruth] = [r for r in log.records if isinstance(r, cls)]
        want: list[NavSample | GroundTruth] = [r for r in plaza1.messages if isinstance(r, cls)]
        assert len(got) == len(want) == ROWS + 1
        for g, w in zip(got, want, strict=True):
            # Positions are float64 in an Odometry message: exact; the stamp is whole nanoseconds.
            assert (g.vehicle, g.north, g.east, g.depth) == (w.vehicle, w.north, w.east, w.depth)
            assert g.t == from_ns(to_ns(w.t))
            assert abs(math.remainder(g.heading - w.heading, math.tau)) <= HEADING_TOL
    got_r, want_r = _of(log.records, RangeMeasurement), _of(plaza1.messages, RangeMeasurement)
    assert len(got_r) == len(want_r) == plaza1.quirks.ranges_kept
    for gr, wr in zip(got_r, want_r, strict=True):
        assert (gr.t, gr.src, gr.dst, gr.sigma_m) == (from_ns(to_ns(wr.t)), wr.src, wr.dst, wr.sigma_m)
        assert gr.range_m == float(np.float32(wr.range_m))
        assert gr.range_m == pytest.approx(wr.range_m, rel=RANGE_REL_TOL, abs=0.0)


def test_pyfg_holds_the_model_covariances_and_the_beacon_priors(plaza1: PlazaData) -> None:
    graph, notes = plaza_graph(plaza1, beacon_sigma_m=SURVEY_SIGMA_M)
    assert "vehicle 'robot' is robot A" in notes
    assert len(graph.poses) == ROWS + 1
    assert len(graph.pose_edges) == ROWS
    assert len(graph.ranges) == plaza1.quirks.ranges_kept
    # The start prior: the drift prior's origin sigmas, 0.5 m and 5 deg.
    assert graph.pose_priors[0].covariance == (0.25, 0.0, 0.0, 0.25, 0.0, math.radians(5.0) ** 2)
    # A step's sigmas: 2 % of its length along, 1 % across, 60 deg/sqrt(h) over its duration.
    k = max(range(ROWS), key=lambda i: math.hypot(graph.pose_edges[i].dx, graph.pose_edges[i].dy))
    edge, before, after = graph.pose_edges[k], graph.poses[k], graph.poses[k + 1]
    length, dt = math.hypot(edge.dx, edge.dy), after.t - before.t
    assert 0.01 * length > MIN_SIGMA_M  # both position sigmas above the graph's floor
    walk = math.radians(60.0) * math.sqrt(dt / 3600.0)
    tol = float_tolerance(scale=length**2, n_ops=8)
    cxx, cxy, cxt, cyy, cyt, ctt = edge.covariance
    assert (cxy, cxt, cyt) == (0.0, 0.0, 0.0)
    assert cxx == pytest.approx((0.02 * length) ** 2, abs=tol)
    assert cyy == pytest.approx((0.01 * length) ** 2, abs=tol)
    assert ctt == pytest.approx(walk**2, rel=float_tolerance(1.0, 8))
    # Each beacon: a VERTEX_XY at its survey and a prior there with its sigma, from its first range on.
    by_name = {lm.name: lm for lm in graph.landmarks}
    assert sorted((lm.x, lm.y) for lm in graph.landmarks) == sorted(plaza1.beacons.values())
    first: dict[str, float] = {}
    for r in graph.ranges:
        first.setdefault(r.b, r.t)
    for prior in graph.landmark_priors:
        assert (prior.x, prior.y) == (by_name[prior.name].x, by_name[prior.name].y)
        assert prior.covariance == (SURVEY_SIGMA_M**2, 0.0, SURVEY_SIGMA_M**2)
        assert prior.t == first[prior.name]
    assert parse_pyfg(format_pyfg(graph), "plaza1.pyfg") == graph  # written exactly


def test_pyfg_export_reads_back_as_the_log_with_its_beacons(plaza1: PlazaData, tmp_path: Path) -> None:
    (path,) = export_plaza(plaza1, tmp_path / "plaza1.pyfg", beacon_sigma_m=SURVEY_SIGMA_M)
    log = read_log(path)
    assert log.topic_map is not None
    beacons = {b.name: (b.north, b.east, b.sigma_m) for b in log.topic_map.beacons}
    assert sorted(beacons.values()) == sorted((n, e, SURVEY_SIGMA_M) for n, e in plaza1.beacons.values())
    assert any(line.startswith("landmark L0 is a fixed beacon at north") for line in log.report.lines())
    truth = _of(log.records, GroundTruth)
    assert [(g.t, g.north, g.east) for g in truth] == [
        (w.t, w.north, w.east) for w in _of(plaza1.messages, GroundTruth)
    ]
    dr = _of(log.records, NavSample)
    # DR is recomposed from the edges: one relative() and one compose() a step (a cos and a sin each,
    # about 12 products and sums), over the chain; scale: the site plus the path length.
    path_m = sum(math.hypot(e.dx, e.dy) for e in plaza_graph(plaza1)[0].pose_edges)
    tol = float_tolerance(scale=100.0 + path_m, n_ops=ROWS * (4 * LIBM_ULPS + 12))
    for g, w in zip(dr, _of(plaza1.messages, NavSample), strict=True):
        assert g.t == w.t
        assert (g.north, g.east) == pytest.approx((w.north, w.east), abs=tol)
    ranges = _of(log.records, RangeMeasurement)
    names = {(lm.x, lm.y): lm.name for lm in plaza_graph(plaza1)[0].landmarks}
    assert [(r.t, r.dst, r.range_m) for r in ranges] == [
        (w.t, names[plaza1.beacons[w.dst]], w.range_m) for w in _of(plaza1.messages, RangeMeasurement)
    ]


def test_model_noise_defaults_are_the_bench_tuning() -> None:
    noise = ModelEdgeNoise()
    assert (noise.odometry, noise.prior) == (PLAZA_ODOMETRY, PLAZA_PRIOR)
    # A standing step over 0.1 s: the 1 mm floor on position, the walk on heading.
    cov = noise.step_covariance((0.0, 0.0, 0.0), 0.1)
    assert cov[0] == cov[3] == MIN_SIGMA_M**2


def test_an_export_never_overwrites_and_refuses_bad_names(plaza1: PlazaData, tmp_path: Path) -> None:
    taken = tmp_path / "plaza1.toml"
    taken.write_text("keep")
    with pytest.raises(OutputError, match=r"plaza1.toml exists; choose a new name or remove it"):
        export_plaza(plaza1, tmp_path / "plaza1.bag")
    assert not (tmp_path / "plaza1.bag").exists()
    assert taken.read_text() == "keep"
    with pytest.raises(ConfigError, match=r"cannot export to \.csv; give a \.pyfg, \.bag, \.db3 or \.mcap name$"):
        export_plaza(plaza1, tmp_path / "plaza1.csv")
    with pytest.raises(ConfigError, match=r"a PyFG file holds its beacons itself; drop the topic map$"):
        export_plaza(plaza1, tmp_path / "plaza1.pyfg", tmp_path / "map.toml")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["plaza3", "out.pyfg"],
            r"IN plaza3: no such file, and no dataset of that name; .* or a dataset: plaza1, plaza2$",
        ),
        (["plaza1", "out.pyfg", "--odom-sigma", "0.1"], r"--odom-sigma: dataset plaza1 gives its own odometry noise"),
        (["plaza1", "out.mcap", "--overwrite"], r"--overwrite: a dataset export never replaces files; remove "),
    ],
)
def test_dataset_refusals_are_one_line(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["convert", *argv]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert re.search(message, err[0]), err[0]
    assert list(tmp_path.iterdir()) == []

"""``coopnav bench plaza``: DR, the fixed-beacon EKF and the fleet graph on CMU Plaza1 and Plaza2.

The factor graphs run through the path a user takes with their own log: each
dataset is exported as a PyFG file (:func:`coopnav.datasets.plaza_export.export_plaza`,
what ``coopnav convert plaza1 plaza1.pyfg`` writes), its tuning written as a
``--config`` TOML, and ``coopnav smooth plaza1.pyfg --config fg-batch.toml``
run in-process (:func:`coopnav.cli.main.main`); the track it writes
(``tracks/A.csv``) is scored. The EKF variants and DR take the loader's message
stream (:func:`coopnav.datasets.load_plaza`) and the beacons' surveyed
positions: the CLI has no fixed-beacon EKF view. Every estimator is scored on
its position against ground truth at every GT time, unaligned: RMSE, max
error, and wall time (for a graph, the whole ``coopnav smooth`` run: reading
the file, solving, writing its outputs; for the EKF, reading the stream and
filtering). Variants: plain ranges; a range bias per beacon; a range scale
error common to all beacons (what the range residuals against GT show, see
``plaza.md``).

Writes ``plaza.json`` (``{dataset: {estimator: {rmse_m, max_m, wall_s}}}``),
``plaza.md`` (the table, the quirks report and the tuning) and ``plaza.png``
(GT, DR and the best factor graph track), all or nothing, and prints the
numbers beside those of the ``plaza.json`` it replaces.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import logging
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.options import BenchOptions
from benchmarks.plaza_report import compare, figure, markdown
from benchmarks.published import stage_json_md
from coopnav.cli.main import main
from coopnav.datasets import PlazaData, load_plaza
from coopnav.datasets.plaza_export import DATASETS as PLAZA_DATASETS
from coopnav.datasets.plaza_export import PLAZA_ODOMETRY, PLAZA_PRIOR, export_plaza
from coopnav.errors import CoopnavError, TrajectoryError
from coopnav.estimators.beacon_ekf import BeaconEkf, BeaconEkfConfig
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.parts import Kernel, Mode, OdometryNoise, RangeModel, RobustKernel, SolverConfig
from coopnav.eval import Truth, score_position
from coopnav.io.estimatorfile import estimator_configs_to_toml
from coopnav.io.formats.pyfg_graph import ROBOT_LETTERS
from coopnav.io.publish import staged_files
from coopnav.io.tables import format_table
from coopnav.models.drift import DriftPrior
from coopnav.plots.render import figure_bytes
from coopnav.trajectory import Trajectory

_LOG = logging.getLogger(__name__)
DATASETS: tuple[str, ...] = PLAZA_DATASETS
#: The robot's name in the PyFG export (its first robot letter), so in ``coopnav smooth``'s tracks.
ROBOT = ROBOT_LETTERS[0]

# --- tuning (plaza.md explains each choice) -----------------------------------------------------
#: Wheel odometry on paving (2 % along track, 1 % across, 60 deg/sqrt(h) heading walk) and the
#: start pose's prior (0.5 m, 5 deg): the dataset export's, which its PyFG covariances carry.
ODOMETRY = PLAZA_ODOMETRY
PRIOR = PLAZA_PRIOR
#: Range sigma per model: the spread of the residual against GT that the model leaves
#: (per-beacon bias: 1.0-1.8 m, so 2 m; plain ranges also carry the 2.8 m bias, so 3 m;
#: a common scale leaves 0.5 m).
RANGE_SIGMA_M: dict[str, float] = {"plain": 3.0, "bias": 2.0, "scale": 0.5}
#: Huber at its 95 %-efficiency width: quadratic inside 1.345 sigma, linear outside, so it never
#: discards a range (no range here is a gross outlier: none is 7 m off GT) but tempers the long tail.
ROBUST: Kernel = "huber"
ROBUST_K = 1.345
#: Bias prior: the per-beacon medians are 1.9-3.7 m, so a zero-mean 5 m sigma does not pull them.
BIAS_SIGMA_M = 5.0
#: Incremental updates every 25 ranges, GTSAM's Plaza example's; its 150-range batch start too.
UPDATE_EVERY = 25
START_RANGES = 150


def _parts(variant: str) -> tuple[DriftPrior, OdometryNoise, RangeModel]:
    """The prior, DR noise and range model both estimators share for one range model."""
    ranges = RangeModel(sigma_m=RANGE_SIGMA_M[variant], bias=variant == "bias", bias_sigma_m=BIAS_SIGMA_M,
                        scale=variant == "scale")  # fmt: skip
    return PRIOR, ODOMETRY, ranges


def graph_config(mode: Mode, variant: str) -> GraphConfig:
    """The fleet graph's settings for one mode and range model (``plain``, ``bias``, ``scale``); no beacons.

    The beacons come with the log (the PyFG file's landmark priors), as a user's would.
    """
    prior, odometry, ranges = _parts(variant)
    solver = SolverConfig(mode=mode, update_every=UPDATE_EVERY, start_ranges=START_RANGES, factorization="CHOLESKY")
    # One model in both modes, the odometry scales held (``scale_unknown="off"``; with "auto" the
    # fleet batch would find them at its end and iSAM2 carry them): the benchmark's committed model.
    # The tuned rows hold their noise (calibrate="off"); ``fg-batch-defaults`` is the untuned, calibrated run.
    return GraphConfig(solver=solver, prior=prior, odometry=odometry, ranges=ranges,
                       robust=RobustKernel(ROBUST, ROBUST_K), scale_unknown="off", calibrate="off")  # fmt: skip


def config_toml(mode: Mode, variant: str) -> str:
    """The ``--config`` file of one graph variant: its ``[estimator.fg-MODE]`` table."""
    return estimator_configs_to_toml({f"fg-{mode}": graph_config(mode, variant)})


def ekf_config(data: PlazaData, variant: str) -> BeaconEkfConfig:
    """The EKF's settings for one range model (the same DR and range noise as the graph's)."""
    prior, odometry, ranges = _parts(variant)
    return BeaconEkfConfig(beacons=dict(data.beacons), vehicle=data.vehicle, prior=prior, odometry=odometry,
                           ranges=ranges)  # fmt: skip


def run_dr(data: PlazaData, log: Path) -> Trajectory:
    """DR itself: the loader's integration of the increments from the GT start pose."""
    return data.dr


def run_ekf(data: PlazaData, log: Path, variant: str) -> Trajectory:
    """The fixed-beacon EKF over the stream."""
    ekf = BeaconEkf(ekf_config(data, variant))
    for msg in data.messages:
        ekf.add(msg)
    return ekf.trajectory()


def run_graph(data: PlazaData, log: Path, mode: Mode, variant: str) -> Trajectory:
    """``coopnav smooth LOG --config FILE`` on the exported PyFG file, its track read back.

    Batch is Levenberg-Marquardt from the incremental solution; ``isam2`` is
    iSAM2's own estimate at the end of the log (no polishing), so the two differ
    by what incremental solving costs.

    Args:
        data: The dataset (for the vehicle's name).
        log: Its PyFG export.
        mode: The solver.
        variant: The range model; ``"defaults"``: no ``--config`` at all (every default, the
            calibration and the beacons' range scale included), as a new user runs it.

    Returns:
        The smoothed track, at every DR sample (the GT times).
    """
    name = f"fg-{mode}-{variant}"
    config, out = log.with_name(f"{name}.toml"), log.with_name(f"smooth-{log.stem}-{name}")
    settings: list[str] = []
    if variant != "defaults":
        config.write_text(config_toml(mode, variant))
        settings = ["--config", str(config)]
    with contextlib.redirect_stdout(io.StringIO()):  # its score table: this bench prints its own
        code = main(["smooth", str(log), *settings, "--out", str(out), "--overwrite"])
    if code != 0:
        raise CoopnavError(f"coopnav smooth {log} {' '.join(settings)} failed (exit {code}); see its message above")
    with (out / "tracks" / f"{ROBOT}.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    column = {k: np.array([float(r[k]) for r in rows]) for k in ("t", "north", "east", "heading")}
    return Trajectory(data.vehicle, column["t"], column["north"], column["east"], column["heading"])


def estimators() -> dict[str, Callable[[PlazaData, Path], Trajectory]]:
    """Estimator name -> runner (the dataset, and its PyFG export)."""
    out: dict[str, Callable[[PlazaData, Path], Trajectory]] = {"dr": run_dr}
    for variant, suffix in (("plain", ""), ("bias", "-bias"), ("scale", "-scale")):
        out[f"ekf{suffix}"] = lambda d, p, v=variant: run_ekf(d, p, v)  # type: ignore[misc]
        modes: tuple[Mode, ...] = ("batch", "isam2")
        for mode in modes:
            out[f"fg-{mode}{suffix}"] = lambda d, p, m=mode, v=variant: run_graph(d, p, m, v)  # type: ignore[misc]
    out["fg-batch-defaults"] = lambda d, p: run_graph(d, p, "batch", "defaults")
    return out


def score(track: Trajectory, data: PlazaData) -> dict[str, float]:
    """RMSE and max of the position error against GT at the track's times (every one inside GT's span)."""
    got = score_position(track, Truth({data.vehicle: data.truth}, {data.vehicle: data.dr}))
    if got is None or got.stats is None or got.unscored:
        raise TrajectoryError(f"{track.vehicle}: track times lie outside GT's span; evaluate it at the GT times")
    return got.stats.as_dict(names=("rmse", "max"))


def measure(
    datasets: tuple[str, ...] = DATASETS, max_rows: int | None = None, only: tuple[str, ...] | None = None
) -> tuple[dict[str, dict[str, dict[str, float]]], dict[str, Any]]:
    """Run every estimator on every dataset.

    Args:
        datasets: Which datasets.
        max_rows: Truncate each to its first DR rows (smoke runs).
        only: Run only these estimators (default: all).

    Returns:
        ``(results, extras)``: the numbers, and per dataset the quirks, and the GT, DR and
        best graph tracks for the plot.
    """
    results: dict[str, dict[str, dict[str, float]]] = {}
    extras: dict[str, Any] = {}
    runners = {k: v for k, v in estimators().items() if only is None or k in only}
    for name in datasets:
        data = load_plaza(name, max_rows=max_rows)  # type: ignore[arg-type]
        per: dict[str, dict[str, float]] = {}
        tracks: dict[str, Trajectory] = {}
        with tempfile.TemporaryDirectory(prefix=f"coopnav-{name}-") as work:
            (log,) = export_plaza(data, Path(work) / f"{name}.pyfg")
            for est, runner in runners.items():
                started = time.perf_counter()
                track = runner(data, log)
                wall = time.perf_counter() - started
                per[est] = {**score(track, data), "wall_s": wall}
                tracks[est] = track
                _LOG.info("%s %s: RMSE %.3f m, max %.2f m, %.1f s", name, est, per[est]["rmse_m"], per[est]["max_m"],
                          wall)  # fmt: skip
        results[name] = per
        graphs = [k for k in per if k.startswith("fg-batch")]
        best = min(graphs, key=lambda k: per[k]["rmse_m"]) if graphs else None
        extras[name] = {
            "quirks": data.quirks,
            "truth": data.truth.positions.tolist(),
            "dr": data.dr.positions.tolist(),
            "best": best,
            "best_track": tracks[best].positions.tolist() if best else None,
            "beacons": dict(data.beacons),
        }
    return results, extras


def write(results: dict[str, dict[str, dict[str, float]]], extras: dict[str, Any], out_dir: Path) -> None:
    """Write ``plaza.json``, ``plaza.md`` and ``plaza.png`` together."""
    with staged_files(out_dir) as stage:
        stage_json_md(stage, "plaza", results, markdown(results, extras))
        (stage / "plaza.png").write_bytes(figure_bytes(figure(extras), "png"))


def run(out_dir: Path, options: BenchOptions | None = None) -> int:
    """Run the benchmark and write its results.

    Args:
        out_dir: The results directory.
        options: ``coopnav bench``'s options; unused (two fixed datasets, no seeds).

    Returns:
        0.
    """
    before = out_dir / "plaza.json"
    old = json.loads(before.read_text()) if before.is_file() else {}
    results, extras = measure()
    print(format_table(compare(old, results)), end="")
    write(results, extras, out_dir)
    return 0

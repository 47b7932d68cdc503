"""``coopnav bench speed``: what each output of ``coopnav smooth`` costs to write.

One estimator's result (``fg-batch``, ``--calibrate off``) on a bag, then each
output written on its own, as :func:`coopnav.cli.smooth_run.write_outputs`
writes it (the same helpers): ``corrections.csv``, ``trajectories.csv``, the
bag (``compact``, the default, and ``full``), ``smooth.json`` and ``smooth.png``;
then the whole :func:`~coopnav.cli.smooth_run.write_outputs` for each
``--bag`` (staged and published, as the command does). The log is read first
with :func:`coopnav.io.log.read_log`, as the command has read it, so what is
already loaded (rosbags' type store) is not charged to the writing.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopnav.cli.smooth import BAG_MODES, DEFAULT_BAG_RATE_HZ
from coopnav.cli.smooth_files import correction_rows, trajectory_columns, write_bag
from coopnav.cli.smooth_run import find_pair, write_outputs
from coopnav.cli.smooth_summary import log_start
from coopnav.io.log import read_log
from coopnav.io.publish import claim_output
from coopnav.io.tables import format_csv, format_csv_columns
from coopnav.pipeline.replay import replay_log
from coopnav.plots.render import figure_bytes
from coopnav.plots.smooth import DPI, smooth_figure


def _seconds(write: Callable[[], object]) -> float:
    started = time.perf_counter()
    write()
    return time.perf_counter() - started


def output_costs(bag: Path, pair: tuple[str, str]) -> dict[str, Any]:
    """Seconds to write each output of ``coopnav smooth`` for one estimator, and the whole of them per ``--bag``.

    Args:
        bag: The log.
        pair: ``(lv, fv)``.

    Returns:
        ``per_output`` (seconds per file), ``write_outputs`` (seconds per ``--bag`` mode) and its
        ``cpu_s`` (this process's CPU time: less inflated by other jobs on shared cores),
        ``samples`` (the tracks' length) and ``estimates``.
    """
    log = read_log(bag)
    result = replay_log(log.records, "fg-batch", find_pair(log, *pair), calibrate="off")
    t0 = log_start(log)
    summary = {"estimators": [result.summary()], "configs": {"fg-batch": dataclasses.asdict(result.config)}}
    with tempfile.TemporaryDirectory(prefix="coopnav-speed-outputs-") as tmp:
        out = Path(tmp)
        per_output = {
            "corrections.csv": _seconds(lambda: (out / "c.csv").write_text(format_csv(correction_rows(result, t0)))),
            "trajectories.csv": _seconds(
                lambda: (out / "t.csv").write_text(format_csv_columns(trajectory_columns(result, t0)))
            ),
            "smoothed.bag (compact)": _seconds(
                lambda: write_bag(out / "c.bag", result, log.path, "compact", DEFAULT_BAG_RATE_HZ)
            ),
            "smoothed.bag (full)": _seconds(
                lambda: write_bag(out / "f.bag", result, log.path, "full", DEFAULT_BAG_RATE_HZ)
            ),
            "smooth.json": _seconds(lambda: (out / "s.json").write_text(json.dumps(summary, indent=2) + "\n")),
            "smooth.png": _seconds(
                lambda: (out / "s.png").write_bytes(figure_bytes(smooth_figure([result], t0), "png", DPI))
            ),
        }
        whole, cpu = {}, {}
        for mode in BAG_MODES:
            with claim_output(out / f"smooth-{mode}") as claim:
                started = time.process_time()
                whole[mode] = _seconds(lambda: write_outputs(claim, log, [result], mode, DEFAULT_BAG_RATE_HZ))  # noqa: B023
                cpu[mode] = time.process_time() - started
    return {"per_output": per_output, "write_outputs": whole, "cpu_s": cpu, "samples": len(result.lv_track),
            "estimates": len(result.estimates)}  # fmt: skip

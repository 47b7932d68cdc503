"""The fleet view's pair files: ``pairs/<a>~<b>.csv`` per ranged pair, and what ``fleet.json`` says of them.

Each file has the pair view's ``trajectories.csv`` columns
(:func:`~coopnav.cli.smooth_files.track_columns`) with ``fv`` the link's first
vehicle (its DR the frame) and ``lv`` its second, so
``coopnav smooth LOG --fv a --lv b`` gives a file to compare it with, row by
row (:mod:`coopnav.pipeline.fleet_pairs`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from coopnav.cli.smooth_files import track_columns
from coopnav.io.tables import format_csv_columns
from coopnav.pipeline.fleet_pairs import PAIR_FRAME, PairTrack, pair_summaries

#: The directory of the pair files, inside the output.
PAIRS_DIR = "pairs"


def pairs_summary(pairs: Mapping[str, PairTrack]) -> dict[str, Any]:
    """``fleet.json``'s ``pairs``: the frame they are in, each pair's file, roles and score.

    Args:
        pairs: Link -> its track.

    Returns:
        The entry.
    """
    rows = [row | {"file": f"{PAIRS_DIR}/{row['link']}.csv"} for row in pair_summaries(pairs)]
    return {"frame": PAIR_FRAME, "links": rows}


def write_pairs(stage: Path, pairs: Mapping[str, PairTrack], t0: float) -> None:
    """Write ``pairs/<link>.csv`` for every pair into the staging directory (nothing when there is none).

    Args:
        stage: The output's staging directory.
        pairs: Link -> its track.
        t0: The log's start (s), for ``t_rel_s``.
    """
    if not pairs:
        return
    (stage / PAIRS_DIR).mkdir()
    for link, track in sorted(pairs.items()):
        (stage / PAIRS_DIR / f"{link}.csv").write_text(
            format_csv_columns(track_columns(track.lv_track, track.fv_track, t0))
        )

"""A bench's JSON and Markdown written together (all or nothing), its table printed, the files named."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from coopnav.io.publish import staged_files

#: Every result file's JSON indent: one layout, so a re-run's diff shows numbers, not whitespace.
RESULT_INDENT = 2


def result_json(measured: Any) -> str:
    """A result file's JSON text (``measured`` as every bench writes it)."""
    return json.dumps(measured, indent=RESULT_INDENT) + "\n"


def stage_json_md(stage: Path, stem: str, measured: Any, md: str) -> None:
    """Write ``<stem>.json`` and ``<stem>.md`` into a staging directory (beside a bench's other files)."""
    (stage / f"{stem}.json").write_text(result_json(measured))
    (stage / f"{stem}.md").write_text(md)


def publish_json_md(out_dir: Path, stem: str, measured: dict[str, Any], md: str, table: str) -> None:
    """Write ``<stem>.json`` (``measured``) and ``<stem>.md``, print the table and what was written.

    Args:
        out_dir: The results directory.
        stem: The files' name (``foreign`` -> ``foreign.json``, ``foreign.md``).
        measured: The numbers, with their ``wall_s``.
        md: The Markdown page.
        table: The table printed to the console.
    """
    with staged_files(out_dir) as stage:
        stage_json_md(stage, stem, measured, md)
    print(table, end="")
    print(f"{stem.replace('_', '-')}: {measured['wall_s']:.0f} s; wrote {out_dir}/{stem}.json")

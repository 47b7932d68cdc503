"""A bench's JSON and Markdown written together (all or nothing), its table printed, the files named."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from coopnav.io.publish import staged_files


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
        (stage / f"{stem}.json").write_text(json.dumps(measured, indent=1) + "\n")
        (stage / f"{stem}.md").write_text(md)
    print(table, end="")
    print(f"{stem.replace('_', '-')}: {measured['wall_s']:.0f} s; wrote {out_dir}/{stem}.json")

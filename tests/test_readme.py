"""The README's library example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run(capsys: pytest.CaptureFixture[str]) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has no python example"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {})
    out = capsys.readouterr().out
    # Two lines from the corrections, three from the estimators, one from the planner.
    lines = out.strip().splitlines()
    assert len(lines) == 6
    assert lines[-1] == "follow (192.0, 0.0) 1.61 False"
    assert "nan" not in out

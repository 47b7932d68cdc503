"""The README's library example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from coopnav.estimators import registry

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_blocks_run(capsys: pytest.CaptureFixture[str]) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has no python example"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {})
    out = capsys.readouterr().out
    # Two lines from the corrections, one per registered estimator, one from the planner, one onboard.
    lines = out.strip().splitlines()
    assert len(lines) == 9
    assert lines[2:7] == [f"{name} {name == 'fg-batch'} [0. 0.]" for name in registry.names()]
    assert lines[-2] == "follow (192.0, 0.0) 1.61 False"
    # The carrot d_min = 8 m astern of the LV's waypoint: the EKF's covariance carries the drift, so
    # Eq. 27 adds nothing (and offset_sigmas is 0).
    assert lines[-1] == "follow (292.0, 0.0) 1.59 0"  # two ranges: too few for the EKF's global start
    assert "nan" not in out

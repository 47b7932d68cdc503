"""The layering contracts in pyproject.toml: kept by the project, and able to fail.

``lint-imports`` (``make lint``) checks them on every ``make test``; these tests
also show that each contract catches a violating import, by running the same
contracts on a skeleton of the packages with one bad import added.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
CONFIG: dict[str, Any] = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["tool"]["importlinter"]
OWN_ROOTS = ("coopnav", "sim", "benchmarks")
LINT = "from importlinter.cli import lint_imports_command; lint_imports_command()"


def lint_imports(cwd: Path, config: Path) -> subprocess.CompletedProcess[str]:
    """Run ``lint-imports`` on the packages importable from ``cwd`` only (no PYTHONPATH)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"NO_COLOR": "1", "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-c", LINT, "--config", str(config), "--no-cache"],
                          cwd=cwd, env=env, capture_output=True, text=True, check=False, timeout=300)  # fmt: skip


def test_the_project_keeps_its_layering_contracts() -> None:
    done = lint_imports(ROOT, PYPROJECT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{len(CONFIG['contracts'])} kept, 0 broken" in done.stdout


def test_the_import_graph_has_every_module_of_the_project() -> None:
    # grimp skips a directory without __init__.py unless it is a root package of its
    # own (coopnav/estimators is one): a new one would silently escape every contract.
    graph = grimp.build_graph(*CONFIG["root_packages"], cache_dir=None)
    on_disk = set()
    for root in OWN_ROOTS:
        for path in (ROOT / root).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            on_disk.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    missing = sorted(on_disk - graph.modules)
    assert not missing, f"add their packages to [tool.importlinter] root_packages: {missing}"


# --- the contracts can fail ------------------------------------------------------------------------


def _section(text: str) -> str:
    lines = text.splitlines()
    start = lines.index("[tool.importlinter]")
    end = next(
        (i for i in range(start + 1, len(lines)) if lines[i].startswith("[") and "tool.importlinter" not in lines[i]),
        len(lines),
    )
    return "\n".join(lines[start:end]) + "\n"


#: What the skeleton always holds: the import the matplotlib contract's ignore_imports expects.
BASE_FILES = {"coopnav.plots.render": "import matplotlib\n"}


def skeleton(tmp_path: Path, files: dict[str, str]) -> Path:
    """Every package the contracts name, empty, plus ``files`` (module name -> source); the config to check it."""
    nested_roots = {r for r in CONFIG["root_packages"] if "." in r}  # namespace packages, as in the real tree
    names = set(CONFIG["root_packages"])
    for contract in CONFIG["contracts"]:
        names |= set(contract["source_modules"]) | set(contract["forbidden_modules"])
    for name in sorted(n for n in names if n.split(".")[0] in OWN_ROOTS):
        package = tmp_path.joinpath(*name.split("."))
        package.mkdir(parents=True, exist_ok=True)
        (package / ("stub.py" if name in nested_roots else "__init__.py")).write_text('"""Empty."""\n')
    for name, source in (BASE_FILES | files).items():
        path = tmp_path.joinpath(*name.split(".")).with_suffix(".py")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(source)
    config = tmp_path / "pyproject.toml"
    config.write_text(_section(PYPROJECT.read_text(encoding="utf-8")))
    return config


def test_the_skeleton_alone_keeps_every_contract(tmp_path: Path) -> None:
    done = lint_imports(tmp_path, skeleton(tmp_path, {}))
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.mark.parametrize(
    ("files", "contract", "chain"),
    [
        ({"coopnav.io.x": "import sim\n"}, "never imports the simulator", "coopnav.io.x -> sim"),
        ({"coopnav.estimators.x": "from benchmarks import cli\n"}, "never imports the simulator",
         "coopnav.estimators.x -> benchmarks"),
        ({"coopnav.models.x": "from coopnav.io import atomic\n"}, "the core imports nothing of the edge",
         "coopnav.models.x -> coopnav.io"),
        ({"coopnav.planner.x": "import coopnav.parallel\n", "coopnav.parallel": "import tqdm\n"},
         "the core imports nothing of the edge", "coopnav.parallel -> tqdm"),
        ({"coopnav.estimators.x": "def later():\n    import rosbags\n"}, "the core imports nothing of the edge",
         "coopnav.estimators.x -> rosbags"),
        ({"coopnav.crlb.x": "import coopnav.estimators.stub\n"}, "coopnav.crlb needs no estimator",
         "coopnav.crlb.x -> coopnav.estimators.stub"),
        ({"coopnav.messages.x": "from coopnav.correction import y\n"}, "sit below estimators",
         "coopnav.messages.x -> coopnav.correction"),
        ({"coopnav.cli.x": "from matplotlib.figure import Figure\n"}, "only coopnav.plots imports matplotlib",
         "coopnav.cli.x -> matplotlib"),
    ],
)  # fmt: skip
def test_a_violating_import_breaks_its_contract(
    tmp_path: Path, files: dict[str, str], contract: str, chain: str
) -> None:
    done = lint_imports(tmp_path, skeleton(tmp_path, files))
    assert done.returncode == 1, done.stdout + done.stderr
    broken = [line for line in done.stdout.splitlines() if " BROKEN" in line]
    assert any(contract in line for line in broken), done.stdout
    assert chain in done.stdout

"""Where the simulator's bundled files live, importable without loading the simulator.

``coopnav sim --help`` lists the bundled scenarios, and that must not import the
physics (:mod:`sim.scenario` pulls in every model).
"""

from __future__ import annotations

from pathlib import Path

#: The bundled scenario files (``*.toml``), runnable by name.
SCENARIOS_DIR = Path(__file__).parent / "scenarios"

"""Estimator settings from a TOML table, for ``coopnav smooth --config`` and sim scenarios.

The fleet view of ``coopnav smooth`` reads one factor graph's table from the same
file (:func:`fleet_config_from_file`).

An estimator's table holds the keys of its registered config class
(:attr:`~coopnav.estimators.registry.EstimatorSpec.config_type`), nested as the
config's parts are::

    [estimator.fg-batch.prior]
    origin_sigma_m = 100.0

    [estimator.ekf.gate]
    probability = 0.99

The pair comes from the log or the scenario, and a field the estimator's name
fixes (``solver.mode`` of ``fg-batch``) may not be set: each refusal is one
line naming the key and the fix.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.estimators.graph import GraphConfig
from coopnav.estimators.protocol import Pair
from coopnav.io.configfile import from_mapping, load_toml, toml_string


def estimator_config_from_table(name: str, table: object, where: str) -> Any:
    """One estimator's config from a table of its keys.

    Args:
        name: The estimator's registry name.
        table: The table.
        where: Its path in the file, for messages.

    Returns:
        An instance of the estimator's config class (default pair; the registry sets
        the pair and the name's fixed fields when it makes the estimator).

    Raises:
        ConfigError: For an unknown name, a fixed field, or a key the class rejects.
    """
    spec = registry.spec(name)
    if isinstance(table, Mapping):
        for path in spec.fixed:
            node: object = table
            for part in path.split("."):
                node = node.get(part, None) if isinstance(node, Mapping) else None
            if node is not None:
                raise ConfigError(f"{where}.{path}: set by the estimator's name {name!r}; remove the key")
    return from_mapping(spec.config_type, table, where, internal={"pair": Pair()})


def estimator_configs_from_file(path: str | Path) -> dict[str, Any]:
    """Every ``[estimator.NAME]`` table of a TOML file, as configs by estimator name.

    Args:
        path: The file.

    Returns:
        Name -> config, in file order.

    Raises:
        ConfigError: If the file has no ``[estimator]`` table or any table is wrong.
    """
    data = load_toml(path, "estimator config")
    extra = sorted(set(data) - {"estimator"})
    if extra:
        raise ConfigError(f"{path}: unknown table {extra[0]!r}; an estimator config file has only [estimator.NAME]")
    tables = data.get("estimator")
    if not isinstance(tables, Mapping) or not tables:
        raise ConfigError(f"{path}: no [estimator.NAME] table; add one, e.g. [estimator.fg-batch.prior]")
    return {name: estimator_config_from_table(name, table, f"estimator.{name}") for name, table in tables.items()}


def fleet_config_from_file(path: str | Path) -> tuple[str, GraphConfig]:
    """The fleet view's factor graph settings: a file's one ``[estimator.NAME]`` table of a graph.

    The fleet view runs one factor graph of every vehicle, so the file names one
    estimator whose config is a :class:`~coopnav.estimators.graph.GraphConfig`
    (``fg-batch``, ``fg-isam2``, ``fg-fixed-lag``: the name fixes the solver's mode).

    Args:
        path: The file.

    Returns:
        The estimator's name and its resolved config (the name's fixed fields set).

    Raises:
        ConfigError: As :func:`estimator_configs_from_file`, or if the file has more than
            one table, or its table is not a factor graph's.
    """
    configs = estimator_configs_from_file(path)
    graphs = [n for n in registry.names() if registry.spec(n).config_type is GraphConfig]
    if len(configs) > 1:
        raise ConfigError(
            f"{path}: the fleet view runs one factor graph, and the file has tables {', '.join(configs)}; "
            f"keep one [estimator.NAME] of {', '.join(graphs)}"
        )
    name, config = next(iter(configs.items()))
    if name not in graphs:
        raise ConfigError(
            f"{path}: [estimator.{name}] is not a factor graph, and the fleet view runs one; "
            f"give [estimator.NAME] of {', '.join(graphs)}, or --lv and --fv for the pair view"
        )
    resolved: GraphConfig = registry.spec(name).resolve(Pair(), config)
    return name, resolved


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(name: str) -> str:
    # TOML's bare keys are letters, digits, '_' and '-'; a link "a~b" needs quotes (JSON's are TOML's).
    return name if _BARE_KEY.fullmatch(name) else toml_string(name)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and not math.isfinite(v):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return toml_string(v)
    return "[" + ", ".join(_value(x) for x in v) + "]"


def _table(lines: list[str], path: str, data: Mapping[str, Any]) -> None:
    """One table's keys, then its sub-tables (``None`` and empty tables are left out: their defaults)."""
    scalars = {k: v for k, v in data.items() if v is not None and not isinstance(v, Mapping)}
    if scalars:
        lines += ["", f"[{path}]", *(f"{_key(k)} = {_value(v)}" for k, v in scalars.items())]
    for k, v in data.items():
        if isinstance(v, Mapping) and v:
            _table(lines, f"{path}.{_key(k)}", v)


def estimator_configs_to_toml(configs: Mapping[str, Any]) -> str:
    """Configs as the ``[estimator.NAME]`` tables :func:`estimator_configs_from_file` reads back.

    The pair and the fields each name fixes are left out (the file may not set them).

    Args:
        configs: Estimator name -> its config.

    Returns:
        The TOML text.
    """
    lines: list[str] = []
    for name, config in configs.items():
        data = dataclasses.asdict(config)
        data.pop("pair", None)
        for path in registry.spec(name).fixed:
            *parents, last = path.split(".")
            node = data
            for part in parents:
                node = node[part]
            node.pop(last, None)
        _table(lines, f"estimator.{name}", data)
    return "\n".join(lines).lstrip("\n") + "\n"

"""Estimator settings from a TOML table, for ``coopnav smooth --config`` and sim scenarios.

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

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from coopnav.errors import ConfigError
from coopnav.estimators import registry
from coopnav.estimators.protocol import Pair
from coopnav.io.configfile import from_mapping, load_toml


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

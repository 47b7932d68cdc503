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

A ``smooth.json`` that ``coopnav smooth`` wrote after calibrating a batch graph
is read as such a file too (:func:`calibrated_configs_from_summary`): its
calibrated graph config, for every graph estimator, as its ``calibrated.toml``
holds it, so the incremental modes take values calibrated on an earlier log.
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
from coopnav.io.configfile import MAX_CONFIG_BYTES, from_mapping, load_toml, toml_string
from coopnav.io.inputs import read_input_text
from coopnav.io.parsing import parse_json

#: The estimators a calibrated batch graph's config serves (``calibrated.toml``, a ``smooth.json``).
CALIBRATED_FOR = ("fg-batch", "fg-isam2", "fg-fixed-lag")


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


def _without(table: Mapping[str, Any], name: str) -> dict[str, Any]:
    """A config's plain values as a table the estimator ``name`` accepts: no pair, fixed fields or nulls."""

    def plain(node: Mapping[str, Any]) -> dict[str, Any]:
        return {k: plain(v) if isinstance(v, Mapping) else v for k, v in node.items() if v is not None}

    out = plain(table)
    out.pop("pair", None)
    for path in registry.spec(name).fixed:
        *parents, last = path.split(".")
        node = out
        for part in parents:
            node = node.get(part, {})
        node.pop(last, None)
    return out


def calibrated_configs_from_summary(path: str | Path) -> dict[str, Any]:
    """The calibrated graph config a ``smooth.json`` reports, for each of :data:`CALIBRATED_FOR`.

    Args:
        path: The ``smooth.json``.

    Returns:
        Name -> config (the first calibrated estimator's, as ``calibrated.toml`` has it).

    Raises:
        ConfigError: If the file is no summary, or no estimator in it was calibrated.
    """
    p = Path(path)
    data = parse_json(read_input_text(p, "smooth summary", ConfigError, MAX_CONFIG_BYTES), str(p), ConfigError)
    calibrated = data.get("calibration") if isinstance(data, Mapping) else None
    configs = data.get("configs") if isinstance(data, Mapping) else None
    if not isinstance(calibrated, Mapping) or not isinstance(configs, Mapping):
        raise ConfigError(f"{p}: not a smooth.json (no 'calibration' and 'configs'); give coopnav smooth's summary")
    name = next((n for n in calibrated if isinstance(configs.get(n), Mapping)), None)
    if name is None:
        raise ConfigError(
            f"{p}: no estimator in it was calibrated; run coopnav smooth with fg-batch and --calibrate auto"
        )
    return {
        n: estimator_config_from_table(n, _without(configs[name], n), f"{p}: configs.{name}") for n in CALIBRATED_FOR
    }


def estimator_configs_from_file(path: str | Path) -> dict[str, Any]:
    """Every ``[estimator.NAME]`` table of a TOML file, as configs by estimator name.

    A ``.json`` file is a ``smooth.json``: :func:`calibrated_configs_from_summary`.

    Args:
        path: The file.

    Returns:
        Name -> config, in file order.

    Raises:
        ConfigError: If the file has no ``[estimator]`` table or any table is wrong.
    """
    if Path(path).suffix == ".json":
        return calibrated_configs_from_summary(path)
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
        _table(lines, f"estimator.{name}", _without(dataclasses.asdict(config), name))
    return "\n".join(lines).lstrip("\n") + "\n"

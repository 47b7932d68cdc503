"""Ground truth the topic map names as files: a vehicle's truth from a TUM trajectory beside the bag.

Motion-capture or survey truth often comes as a TUM file (what ``evo`` reads),
not as a topic of the bag. The map names it per vehicle::

    [vehicles.robot1]
    dr = "/robot1/odom"

    [truth.robot1]                 # a vehicle of the map, with no truth topic of its own
    tum = "robot1_vicon.tum"       # relative to the map's directory (or absolute)

The file is read through the input door (:func:`coopnav.io.formats.tum.read_tum`)
when the bag is, in the TUM convention: ENU (``tx`` east, ``ty`` north, ``tz`` up),
turned into coopnav's NED. Its stamps must be the bag's clock (seconds, as the
header stamps are).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from coopnav.errors import ConfigError
from coopnav.io.configfile import toml_string

#: The one key of a ``[truth.NAME]`` table.
_KEYS = ("tum",)


@dataclass(frozen=True, slots=True)
class TruthFile:
    """One vehicle's ground truth from a TUM file.

    Attributes:
        vehicle: The vehicle (a ``[vehicles.NAME]`` of the map).
        path: The file (resolved against the map's directory when the map was loaded from one).
    """

    vehicle: str
    path: Path

    def __post_init__(self) -> None:
        if not self.vehicle:
            raise ConfigError("truth: a vehicle name is empty; name it as its [vehicles.NAME] table does")
        if not str(self.path):
            raise ConfigError(f'truth.{self.vehicle}.tum is empty; give the TUM file: tum = "truth.tum"')


def truth_files_from_mapping(data: object, where: str, base: Path | None) -> tuple[TruthFile, ...]:
    """The ``truth`` table of a topic map.

    Args:
        data: The table (vehicle -> its table).
        where: The map, for messages.
        base: The map's directory, which relative paths are taken from (``None``: as given).

    Returns:
        The files, in the table's order.

    Raises:
        ConfigError: Naming the key, for a wrong shape, an unknown key or a missing path.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f'{where}: truth must be a table of tables: [truth.robot1] tum = "robot1.tum"')
    out: list[TruthFile] = []
    for name, table in data.items():
        at = f"{where}: truth.{name}"
        if not isinstance(table, Mapping):
            raise ConfigError(f'{at} must be a table: [truth.{name}] tum = "{name}.tum"')
        unknown = sorted(set(table) - set(_KEYS))
        if unknown:
            raise ConfigError(f"{at}: unknown key {unknown[0]!r}; a truth table has {', '.join(_KEYS)}")
        tum = table.get("tum")
        if not isinstance(tum, str):
            raise ConfigError(f'{at}.tum={tum!r}: give the TUM file\'s path as a string: tum = "{name}.tum"')
        path = Path(tum)
        out.append(TruthFile(str(name), path if base is None or path.is_absolute() else base / path))
    return tuple(out)


def check_truth_files(files: Iterable[TruthFile], truth_topics: Mapping[str, str | None]) -> None:
    """Require each file's vehicle in the map, without a truth topic too (one truth source a vehicle).

    Args:
        files: The map's truth files.
        truth_topics: Each vehicle of the map -> its truth topic (``None`` without one).

    Raises:
        ConfigError: Naming the vehicle and the fix.
    """
    known = ", ".join(sorted(truth_topics)) or "none"
    for f in files:
        if f.vehicle not in truth_topics:
            raise ConfigError(f"truth.{f.vehicle}: no vehicle {f.vehicle!r} in the map (vehicles: {known}); "
                              f"add [vehicles.{f.vehicle}] with its dr topic, or name one of them")  # fmt: skip
        topic = truth_topics[f.vehicle]
        if topic is not None:
            raise ConfigError(
                f"truth.{f.vehicle}: the vehicle has the truth topic {topic!r} too; "
                f"give one truth source: remove vehicles.{f.vehicle}.truth or [truth.{f.vehicle}]"
            )


def truth_files_toml(files: Iterable[TruthFile]) -> list[str]:
    """The truth tables as the topic map writes them (paths as resolved), each after a blank line."""
    lines: list[str] = []
    for f in files:
        lines += ["", f"[truth.{toml_string(f.vehicle)}]", f"tum = {toml_string(str(f.path))}"]
    return lines

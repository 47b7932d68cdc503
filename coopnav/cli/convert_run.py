"""What ``coopnav convert`` does (:mod:`coopnav.cli.convert` defines its arguments)."""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from coopnav.datasets import PlazaData, load_plaza
from coopnav.datasets.plaza_export import DATASETS, export_plaza, plaza_beacons
from coopnav.errors import ConfigError, OutputError
from coopnav.io.atomic import atomic_write_text, path_problem
from coopnav.io.bags import BagWriter, load_topic_map
from coopnav.io.bags.bagfile import SUFFIXES, bag_format, ros2_directory
from coopnav.io.bags.beacons import Beacon
from coopnav.io.formats.pyfg import PYFG_SUFFIX, format_pyfg
from coopnav.io.formats.pyfg_records import records_to_graph
from coopnav.io.formats.pyfg_steps import OdometryNoise
from coopnav.io.formats.tum import TUM_SUFFIX, format_tum, read_tum, read_tum_directory
from coopnav.io.inputs import check_input, is_directory
from coopnav.io.log import JSONL_SUFFIX, check_log, read_log
from coopnav.io.missionlog_writer import MissionLogWriter
from coopnav.io.publish import claim_output
from coopnav.io.screen import record_time
from coopnav.limits import DISTANCE_M
from coopnav.messages import GroundTruth, Message, NavSample, Point2
from coopnav.validate import magnitude_at_most, positive

Kind = Literal["bag", "jsonl", "pyfg", "tum", "tum-dir", "dataset"]
_SUPPORTED = "a .bag/.db3/.mcap bag, a .jsonl log, a .pyfg graph, a .tum file or a directory of them"
_GENERATOR = "coopnav convert"


def _kind(path: Path, *, output: bool) -> Kind:
    suffix = path.suffix.lower()
    if suffix == PYFG_SUFFIX:
        return "pyfg"
    if suffix == JSONL_SUFFIX:
        return "jsonl"
    if suffix == TUM_SUFFIX:
        return "tum"
    if bag_format(path) is not None:
        return "bag"
    if output:
        if suffix:
            raise ConfigError(f"OUT {path}: cannot write {suffix} files; write {_SUPPORTED} (no suffix)")
        return "tum-dir"
    return _other_input_kind(path)


def _other_input_kind(path: Path) -> Kind:
    """An IN without a format's suffix: a ROS2 bag or TUM directory, or a dataset's name (a file of that name wins)."""
    if is_directory(path, ConfigError):  # a ROS2 bag has its metadata; anything else holds TUM files
        return "bag" if (path / "metadata.yaml").exists() else "tum-dir"
    if path.suffix or path.exists():
        raise ConfigError(f"IN {path}: not a format coopnav converts; give {_SUPPORTED}")
    if str(path) not in DATASETS:
        raise ConfigError(f"IN {path}: no such file, and no dataset of that name; give {_SUPPORTED}, "
                          f"or a dataset: {', '.join(DATASETS)}")  # fmt: skip
    return "dataset"


def _read(args: argparse.Namespace, kind: Kind) -> tuple[list[Message], dict[str, Any], tuple[Beacon, ...]]:
    """The input's records, metadata and fixed beacons; what the reader repaired or could not carry goes to stderr."""
    meta: dict[str, Any] = {"generator": _GENERATOR, "source": str(args.input)}
    if args.topics is not None and kind != "bag":
        raise ConfigError(f"--topics applies to bags only, and IN {args.input} is {kind}; drop it")
    if kind in ("bag", "jsonl", "pyfg"):  # a PyFG file's landmark priors are its beacons
        log = read_log(args.input, load_topic_map(args.topics) if args.topics else None)
        _say(log.report.lines())
        return list(log.records), {**log.metadata, **meta}, log.beacons
    if kind == "tum":
        return list(read_tum(args.input, args.vehicle or args.input.stem)), meta, ()
    if kind == "dataset":
        data = _dataset(args)
        return list(data.messages), {**meta, "dataset": data.name}, plaza_beacons(data)
    if args.vehicle is not None:
        raise ConfigError(f"--vehicle applies to a single .tum file; {args.input} is a directory of them: drop it")
    return list(read_tum_directory(args.input)), meta, ()


def _dataset(args: argparse.Namespace) -> PlazaData:
    data = load_plaza(str(args.input))  # type: ignore[arg-type]  # _kind checked the name
    _say(data.quirks.notes)
    return data


def _say(lines: Sequence[str]) -> None:
    for line in lines:
        print(f"coopnav convert: {line}", file=sys.stderr)


def _inputs(args: argparse.Namespace, kind: Kind) -> list[Path]:
    """Every path the run reads (checked through the input door first), which OUT must keep clear of."""
    if kind == "dataset":
        return []  # read from the gtsam wheel, not from a path of the user's
    if kind in ("bag", "jsonl"):
        first = check_log(args.input)
    else:
        first = check_input(args.input, "", ConfigError, directory=kind == "tum-dir")
    inputs = [first]
    if bag_format(first) in ("sqlite3", "mcap"):
        inputs.append(first.parent if first.is_file() else ros2_directory(first))
    if args.topics is not None:
        inputs.append(check_input(args.topics, "topic map", ConfigError))
    return inputs


def _resolved(path: Path) -> Path:
    try:
        return path.resolve()
    except (RuntimeError, OSError) as exc:  # a symlink loop: RuntimeError in Python 3.11, OSError later
        raise OutputError(f"OUT {path}: a symbolic link loop on the way; choose a path without one") from exc


def _check_file_output(out: Path, overwrite: bool, inputs: Sequence[Path]) -> None:
    """Refuse a file OUT that cannot be written, is an input, or exists (without ``--overwrite``)."""
    problem = path_problem(out)
    if problem is not None:
        raise OutputError(f"OUT {out}: {problem}")
    dest = _resolved(out)
    for given in inputs:
        source = _resolved(given)
        if dest == source or dest.is_relative_to(source):
            raise OutputError(f"OUT {out} is (inside) the input {given}; choose another path")
    if out.is_dir():
        raise OutputError(f"OUT {out} is a directory; choose a file path")
    if out.exists() and not overwrite:
        raise OutputError(f"OUT {out} exists; choose a new name or pass --overwrite to replace it")


def _write_bag(path: Path, records: Sequence[Message], meta: Mapping[str, Any], beacons: Sequence[Beacon]) -> None:
    with BagWriter(path, meta, beacons) as bag:
        for record in records:
            bag.write(record)


def _bag(out: Path, records: Sequence[Message], meta: Mapping[str, Any], beacons: Sequence[Beacon],
         args: argparse.Namespace, inputs: Sequence[Path]) -> None:  # fmt: skip
    if SUFFIXES[out.suffix.lower()] == "ros1":
        _check_file_output(out, args.overwrite, inputs)
        # BagWriter never replaces a bag: write beside it, then replace it in one rename.
        staged = out.with_name(f".{out.stem}.convert-{os.getpid()}{out.suffix}")
        _write_bag(staged, records, meta, beacons)
        try:
            os.replace(staged, out)
        except OSError as exc:
            with contextlib.suppress(OSError):
                staged.unlink()
            raise OutputError(f"cannot write {out}: {exc.strerror or exc}") from exc
        return
    # A ROS2 bag is a directory: claimed and published whole, like smooth's --out.
    with claim_output(ros2_directory(out), overwrite=args.overwrite, inputs=inputs) as claim, claim.staging() as stage:
        _write_bag(stage / "bag" / out.name, records, meta, beacons)
        for item in (stage / "bag" / out.stem).iterdir():
            os.replace(item, stage / item.name)
        shutil.rmtree(stage / "bag")


def _beacons(specs: Sequence[str]) -> dict[str, Point2]:
    out: dict[str, Point2] = {}
    for spec in specs:
        name, _, rest = spec.partition("=")
        parts = rest.split(",")
        try:
            north, east = (float(p) for p in parts)
        except ValueError:
            raise ConfigError(f"--beacon {spec!r}: give NAME=NORTH,EAST in metres, e.g. bcn1=120.5,-40") from None
        if not name:
            raise ConfigError(f"--beacon {spec!r} names no beacon; give NAME=NORTH,EAST")
        out[name] = (
            magnitude_at_most(f"--beacon {name} north", north, DISTANCE_M, "m"),
            magnitude_at_most(f"--beacon {name} east", east, DISTANCE_M, "m"),
        )
    return out


def _pyfg_beacons(
    held: Sequence[Beacon], flags: Sequence[str]
) -> tuple[dict[str, Point2], dict[str, float], list[str]]:
    """The PyFG landmarks: the log's own beacons, each ``--beacon`` adding one or moving one (a note says which)."""
    given = _beacons(flags)
    positions = {b.name: (b.north, b.east) for b in held}
    sigmas = {b.name: b.sigma_m for b in held}
    notes = [f"--beacon {name}: replaces the log's position {positions[name]} with {given[name]}"
             for name in given if name in positions and positions[name] != given[name]]  # fmt: skip
    return {**positions, **given}, sigmas, notes


def _pyfg_text(records: Sequence[Message], held: Sequence[Beacon], args: argparse.Namespace) -> str:
    if not any(isinstance(r, NavSample) for r in records):
        raise ConfigError(
            f"IN {args.input} has no DR (NavSample) records, and a PyFG graph is built on odometry; "
            "convert a log with DR (a bag, a JSONL log or a PyFG file)"
        )
    if args.odom_sigma is None or args.heading_sigma is None:
        raise ConfigError(
            "PyFG needs each odometry edge's covariance, which coopnav's DR does not carry; "
            "give --odom-sigma M and --heading-sigma RAD (one DR step's noise)"
        )
    noise = OdometryNoise(
        positive("--odom-sigma", args.odom_sigma, "m", DISTANCE_M),
        positive("--heading-sigma", args.heading_sigma, "rad"),
    )
    positions, sigmas, moved = _pyfg_beacons(held, args.beacon)
    graph, notes = records_to_graph(records, noise, positions, sigmas)
    _say([*moved, *notes])
    return format_pyfg(graph)


def _tracks(records: Sequence[Message], track: str) -> dict[str, list[NavSample | GroundTruth]]:
    cls = NavSample if track == "dr" else GroundTruth
    out: dict[str, list[NavSample | GroundTruth]] = {}
    for r in records:
        if isinstance(r, cls):
            out.setdefault(r.vehicle, []).append(r)
    return out


def _tum_name(vehicle: str) -> str:
    if "/" in vehicle or "\0" in vehicle or vehicle.startswith("."):
        raise OutputError(
            f"vehicle {vehicle!r} cannot name a file (a '/', a NUL or a leading '.'); "
            "write it to one .tum file with --vehicle"
        )
    return vehicle + TUM_SUFFIX


def _tum(out: Path, kind: Kind, records: Sequence[Message], args: argparse.Namespace, inputs: Sequence[Path]) -> None:
    tracks = _tracks(records, args.track)
    if not tracks:
        other = "truth" if args.track == "dr" else "dr"
        raise ConfigError(f"IN {args.input} has no {args.track} track to write; try --track {other}")
    if kind == "tum-dir":
        with claim_output(out, overwrite=args.overwrite, inputs=inputs) as claim, claim.staging() as stage:
            for vehicle, track in sorted(tracks.items()):
                (stage / _tum_name(vehicle)).write_text(format_tum(track), encoding="utf-8")
        return
    vehicle = args.vehicle
    if vehicle is None and len(tracks) == 1:
        vehicle = next(iter(tracks))
    if vehicle not in tracks:
        raise ConfigError(
            f"a .tum file holds one vehicle; IN has {args.track} tracks of {', '.join(sorted(tracks))}: "
            "give --vehicle NAME, or a directory OUT for all of them"
        )
    _check_file_output(out, args.overwrite, inputs)
    atomic_write_text(out, format_tum(tracks[vehicle]))


def _check_flags(args: argparse.Namespace, source: Kind, target: Kind) -> None:
    """Refuse a flag the conversion would not use (so a typo'd conversion is not silently something else)."""
    if args.track is not None and not target.startswith("tum"):
        raise ConfigError(f"--track applies to TUM output only, and OUT {args.output} is {target}; drop it")
    if args.vehicle is not None and "tum" not in (source, target):
        raise ConfigError("--vehicle applies to a .tum file only (IN or OUT); drop it")
    for flag, value in (("--odom-sigma", args.odom_sigma), ("--heading-sigma", args.heading_sigma),
                        ("--beacon", args.beacon)):  # fmt: skip
        if value and target != "pyfg":
            raise ConfigError(f"{flag} applies to PyFG output only, and OUT {args.output} is {target}; drop it")
        if value and source == "dataset":
            raise ConfigError(f"{flag}: dataset {args.input} gives its own odometry noise and beacons; drop it")
    if source == "dataset" and target in ("pyfg", "bag") and args.overwrite:
        raise ConfigError(f"--overwrite: a dataset export never replaces files; remove {args.output} first")


def run(args: argparse.Namespace) -> int:
    """Read IN whole, then write OUT (staged, appearing only when complete).

    Args:
        args: Parsed arguments.

    Returns:
        0.
    """
    source, target = _kind(args.input, output=False), _kind(args.output, output=True)
    _check_flags(args, source, target)
    if source == "dataset" and target in ("pyfg", "bag"):
        written = export_plaza(_dataset(args), args.output)
        print(f"wrote {' and '.join(map(str, written))} from dataset {args.input}")
        return 0
    args.track = args.track or "dr"
    inputs = _inputs(args, source)
    if target in ("jsonl", "pyfg"):
        _check_file_output(args.output, args.overwrite, inputs)  # refused before the input is read
    records, meta, beacons = _read(args, source)
    records.sort(key=record_time)  # stable: one time keeps the input's order
    if target == "bag":
        _bag(args.output, records, meta, beacons, args, inputs)
    elif target == "jsonl":
        with MissionLogWriter(args.output, meta, beacons) as log:
            for record in records:
                log.write(record)
    elif target == "pyfg":
        atomic_write_text(args.output, _pyfg_text(records, beacons, args))
    else:
        _tum(args.output, target, records, args, inputs)
    print(f"read {len(records)} records from {args.input}; wrote {args.output}")
    return 0

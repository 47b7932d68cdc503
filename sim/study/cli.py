"""``coopnav study SWEEP``: the thesis's correction study from the command line."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coopnav import limits, parallel, validate
from coopnav.correction import TestPointLayout
from coopnav.errors import ConfigError
from sim.study.sweeps import SWEEPS

SINGLE_RUN = "single-run"


def _checked(parse: Callable[[str], Any], check: Callable[[str, Any], Any], option: str) -> Callable[[str], Any]:
    def convert(text: str) -> Any:
        try:
            value = parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option}={text!r} is not a valid {parse.__name__}") from None
        try:
            return check(option, value)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return convert


def _auto_or(check: Callable[[str, Any], Any]) -> Callable[[str, Any], Any]:
    def inner(option: str, value: Any) -> Any:
        return value if value is None else check(option, value)

    return inner


def _float_or_auto(text: str) -> float | None:
    return None if text.strip().lower() == "auto" else float(text)


_float_or_auto.__name__ = "number or 'auto'"


def _point_list(text: str) -> list[tuple[float, ...]]:
    points = []
    for chunk in text.split(";"):
        values = tuple(float(v) for v in chunk.split(","))
        if len(values) not in (2, 3):
            raise ValueError(chunk)
        points.append(values)
    return points


_point_list.__name__ = "'N,E;N,E[;...]' list"


def _tps(option: str, points: list[tuple[float, ...]]) -> TestPointLayout:
    if len(points) < 2:
        raise ConfigError(f"{option} gives {len(points)} TP; give 2 (two-point) or more (multi-point)")
    rows = [(p[0], p[1], p[2] if len(p) == 3 else 0.0) for p in points]
    return TestPointLayout(tuple(rows), "custom")


def _pair(text: str) -> tuple[float, float]:
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 2:
        raise ValueError(text)
    return values[0], values[1]


_pair.__name__ = "'N,E' pair"


def _values(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


_values.__name__ = "'a,b,c' list of numbers"


def _finite_pair(option: str, pair: tuple[float, float]) -> tuple[float, float]:
    for v in pair:
        validate.magnitude_at_most(option, v, limits.DISTANCE_M, "m")
    return pair


def register(subparsers: argparse._SubParsersAction[Any]) -> None:
    """Add the ``study`` sub-command.

    Args:
        subparsers: The ``coopnav`` sub-command group.
    """
    sweeps = ", ".join(f"{s.name} ({s.figure})" for s in SWEEPS.values())
    p = subparsers.add_parser(
        "study",
        help="the thesis's MATLAB correction study (Ch. V)",
        description=f"Reproduce the thesis's correction study. Sweeps: {sweeps}; and {SINGLE_RUN} (Figs. 53-56).",
    )
    p.add_argument(
        "sweep",
        choices=[*SWEEPS, SINGLE_RUN],
        metavar="SWEEP",
        help=f"one of {[*SWEEPS, SINGLE_RUN]}",
    )
    fl, flauto = float, _float_or_auto

    def opt(flag: str, parse: Callable[[str], Any], check: Callable[[str, Any], Any], help_: str) -> None:
        p.add_argument(flag, type=_checked(parse, check, flag), default=argparse.SUPPRESS, help=help_)

    opt("--speed", fl, lambda o, v: validate.positive(o, v, "m/s", limits.SPEED_MPS), "LV speed, m/s (1.5)")
    opt(
        "--heading-deg",
        fl,
        lambda o, v: validate.in_range(o, v, -360, 360, "deg"),
        "LV heading, deg (0)",
    )
    bias = _auto_or(lambda o, v: validate.in_range(o, v, -180, 180, "deg"))
    opt("--lv-bias-deg", flauto, bias, "LV compass bias, deg, or auto: 0..-3 (auto)")
    opt("--fv-bias-deg", flauto, bias, "FV compass bias, deg, or auto: 0..+3 (auto)")
    opt(
        "--dr-time",
        fl,
        lambda o, v: validate.non_negative(o, v, "s", limits.DURATION_S),
        "DR time before the correction, s (1800)",
    )
    opt(
        "--transit-time",
        flauto,
        _auto_or(lambda o, v: validate.non_negative(o, v, "s", limits.DURATION_S)),
        "s between TPs or auto",
    )
    opt("--delay", fl, lambda o, v: validate.non_negative(o, v, "s", limits.DURATION_S), "comms/ranging delay, s (0)")
    opt(
        "--p-spurious",
        fl,
        lambda o, v: validate.in_range(o, v, 0, 1),
        "probability of a spurious range (0)",
    )
    opt(
        "--max-spurious-m",
        fl,
        lambda o, v: validate.non_negative(o, v, "m", limits.DISTANCE_M),
        "largest spurious range error, m",
    )
    opt(
        "--iterations",
        int,
        lambda o, v: validate.int_at_least(o, v, 1, limits.STUDY_RANGES),
        "repetitions of every bias pair (1)",
    )
    opt("--tps", _point_list, _tps, "TPs in the LV frame 'N,E[,D];N,E[,D][;...]' (Fig. 46 layout)")
    opt("--forced-error", _pair, _finite_pair, "forced initial relative error 'N,E', m (0,0)")
    opt(
        "--corrections",
        int,
        lambda o, v: validate.int_at_least(o, v, 1, limits.STUDY_CORRECTIONS),
        "successive corrections (1)",
    )
    opt("--seed", int, lambda o, v: validate.int_at_least(o, v, 0), "random seed (0)")
    opt("--values", _values, lambda o, v: v, "swept x values 'a,b,c' (the figure's range)")
    p.add_argument(
        "--repeat-model",
        choices=["matlab", "continuous"],
        default=argparse.SUPPRESS,
        help="error carried by repeats",
    )
    p.add_argument("--format", choices=["table", "json", "csv"], default="table", help="output format (table)")
    p.add_argument("--plot", type=Path, default=None, metavar="PATH", help="write the figure (PNG, SVG, PDF)")
    parallel.add_arguments(p)  # a sweep's values run in parallel; single-run is one run
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``coopnav study``.

    Args:
        args: Parsed arguments.

    Returns:
        The exit code.
    """
    # The study itself, its figures (matplotlib) and the executors: imported only when the command runs.
    from sim.study.cli_run import run as run_study  # noqa: PLC0415

    return run_study(args)

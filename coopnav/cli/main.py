"""The ``coopnav`` command: a thin dispatcher over plugin sub-commands.

Sub-commands register through the ``coopnav.commands`` entry-point group
(``register(subparsers)`` adds a parser whose ``handler`` default runs it), so
this package never imports the simulator or the benchmarks that provide some
of them. Errors become one line on stderr and a non-zero exit code.
"""

from __future__ import annotations

import argparse
import logging
import re
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from typing import NoReturn

from coopnav import __version__
from coopnav.errors import CoopnavError

EXIT_ERROR = 1
EXIT_USAGE = 2
# argparse prefixes "argument --x: " to messages that already start with "--x".
_REPEATED_NAME = re.compile(r"argument (?P<opt>[-\w/]+): (?=(?P=opt)\b)")
# A value such as "-200,100;-200,-100" (TPs behind the LV) is not an option:
# argparse only recognises plain negative numbers, so such values are glued to
# their option ("--tps=-200,...") before parsing.
_NEGATIVE_VALUE = re.compile(r"^-\.?\d")

Handler = Callable[[argparse.Namespace], int]


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line naming the option."""

    def error(self, message: str) -> NoReturn:
        """Print ``prog: error: message`` and exit with the usage code.

        Args:
            message: argparse's message.
        """
        message = _REPEATED_NAME.sub("", message)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every installed sub-command.

    Returns:
        The parser.
    """
    parser = OneLineParser(prog="coopnav", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--version", action="version", version=f"coopnav {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (repeatable)")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for ep in sorted(entry_points(group="coopnav.commands"), key=lambda e: e.name):
        register: Callable[[argparse._SubParsersAction[OneLineParser]], None] = ep.load()
        register(subparsers)
    return parser


def _configure_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    logging.basicConfig(stream=sys.stderr, level=level, format="coopnav: %(levelname)s: %(message)s")


def join_negative_values(argv: Sequence[str]) -> list[str]:
    """Attach values that start with a minus sign to the long option before them.

    Args:
        argv: Command-line arguments.

    Returns:
        The arguments, with ``["--tps", "-200,100"]`` turned into ``["--tps=-200,100"]``.
    """
    out: list[str] = []
    for arg in argv:
        prev = out[-1] if out else ""
        if _NEGATIVE_VALUE.match(arg) and prev.startswith("--") and "=" not in prev:
            out[-1] = f"{prev}={arg}"
        else:
            out.append(arg)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Args:
        argv: Arguments (default: ``sys.argv[1:]``).

    Returns:
        The process exit code.
    """
    parser = build_parser()
    args = parser.parse_args(join_negative_values(sys.argv[1:] if argv is None else argv))
    _configure_logging(args.verbose, args.quiet)
    handler: Handler | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return handler(args)
    except CoopnavError as exc:
        print(f"coopnav {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR

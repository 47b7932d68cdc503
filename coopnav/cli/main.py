"""The ``coopnav`` command: a thin dispatcher over plugin sub-commands.

Sub-commands register through the ``coopnav.commands`` entry-point group
(``register(subparsers)`` adds a parser whose ``handler`` default runs it), so
this package never imports the simulator or the benchmarks that provide some
of them. Only the plugin of the command on the command line is loaded; the
others are listed from their entry points, each with the first line of its
module's docstring as its help, read from the source without importing it.
Errors become one line on stderr and a non-zero exit code.
"""

from __future__ import annotations

import argparse
import ast
import importlib.machinery
import importlib.util
import logging
import re
import signal
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import NoReturn

from coopnav import __version__
from coopnav.cli.signals import SIGNAL_EXIT_BASE, Terminated, terminate_raises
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


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser, with ``command``'s plugin loaded and every other command listed.

    Args:
        command: The sub-command that will run (see :func:`command_name`); its
            plugin is the only one imported. ``None`` (or a name no plugin
            provides) imports none, which is enough for ``--help`` and for the
            error naming the commands there are.

    Returns:
        The parser.
    """
    parser = OneLineParser(prog="coopnav", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--version", action="version", version=f"coopnav {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (repeatable)")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    commands, clashes = _installed_commands()
    if clashes:
        parser.error(f"two installed plugins provide the command {clashes[0]}; uninstall one of them")
    for name, ep in sorted(commands.items()):
        if name == command:
            register: Callable[[argparse._SubParsersAction[OneLineParser]], None] = ep.load()
            register(subparsers)
        else:  # listed for --help and the unknown-command error; never parsed with
            subparsers.add_parser(name, help=plugin_summary(ep.module), add_help=False)
    return parser


def _installed_commands() -> tuple[dict[str, EntryPoint], list[str]]:
    commands: dict[str, EntryPoint] = {}
    clashes: list[str] = []
    for ep in entry_points(group="coopnav.commands"):
        other = commands.setdefault(ep.name, ep)
        if other.value != ep.value:
            clashes.append(f"{ep.name!r} ({other.value} and {ep.value})")
    return commands, clashes


def command_name(argv: Sequence[str]) -> str | None:
    """The sub-command named on a command line, found the way argparse will find it.

    None of the top-level options takes a value, so the command is the first
    argument that is not an option (or the one after ``--``).

    Args:
        argv: Command-line arguments.

    Returns:
        The command, or ``None`` if there is none.
    """
    for i, arg in enumerate(argv):
        if arg == "--":
            return argv[i + 1] if i + 1 < len(argv) else None
        if not arg.startswith("-"):
            return arg
    return None


#: The usage a plugin's docstring starts with ("``coopnav smooth LOG``: ..."), left out of its help line.
_USAGE_PREFIX = re.compile(r"^``[^`]*``:\s*")


def plugin_summary(module: str) -> str | None:
    """The first line of a module's docstring, read from its source without importing it.

    The usage that such docstrings start with is left out (argparse shows the
    usage itself), and so is reStructuredText's literal markup.

    Args:
        module: A dotted module name.

    Returns:
        The line, or ``None`` if the module has no readable source or no docstring.
    """
    top, *rest = module.split(".")
    # find_spec of a top-level name imports nothing; for a submodule it would
    # import the parent packages, so those are walked with PathFinder instead.
    spec = importlib.util.find_spec(top)
    name = top
    for part in rest:
        if spec is None or spec.submodule_search_locations is None:
            return None
        name = f"{name}.{part}"
        spec = importlib.machinery.PathFinder.find_spec(name, list(spec.submodule_search_locations))
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        return None
    try:
        doc = ast.get_docstring(ast.parse(Path(spec.origin).read_text(encoding="utf-8")))
    except (OSError, SyntaxError, ValueError):
        return None
    return _USAGE_PREFIX.sub("", doc.splitlines()[0]).replace("``", "") if doc else None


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
    args_in = join_negative_values(sys.argv[1:] if argv is None else argv)
    parser = build_parser(command_name(args_in))
    args = parser.parse_args(args_in)
    _configure_logging(args.verbose, args.quiet)
    handler: Handler | None = getattr(args, "handler", None)
    if handler is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        with terminate_raises():  # a killed run unwinds, so its staged outputs are removed
            return handler(args)
    except CoopnavError as exc:
        print(f"coopnav {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:  # Ctrl-C: every finally block has run by now
        print(f"coopnav {args.command}: interrupted", file=sys.stderr)
        return SIGNAL_EXIT_BASE + signal.SIGINT
    except Terminated as exc:
        print(f"coopnav {args.command}: terminated", file=sys.stderr)
        return int(exc.code or EXIT_ERROR)


if __name__ == "__main__":  # ``python -m coopnav.cli.main``, as the ``coopnav`` script does
    sys.exit(main())

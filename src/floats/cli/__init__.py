"""The ``floats`` command: parse arguments, call the library, print. Nothing else lives here.

Every usage error (bad argument, bad file, bad config) prints one line
``floats <command>: error: <message>`` to stderr and exits with code 2, never a traceback.
Each command group lives in its own module of this package and registers itself with
``register(subparsers)``; the modules only parse and print.
"""

from __future__ import annotations

import argparse
import sys

from floats import __version__
from floats.errors import FloatsError

from . import analysis, experiment, fis, protocol, sail, view
from ._base import EXIT_USAGE, Parser, fail

_GROUPS = (fis, sail, experiment, analysis, protocol, view)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="floats",
        description="Type-1 vs interval type-2 fuzzy control of a sailing boat in noisy wind.",
    )
    parser.add_argument("--version", action="version", version=f"floats {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for group in _GROUPS:
        group.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``floats`` console script. Each subcommand sets ``args.func``,
    a function ``(args) -> int`` that returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return EXIT_USAGE
    prog = f"floats {args.command}"
    try:
        return int(args.func(args) or 0)
    except FloatsError as exc:
        return fail(prog, str(exc))
    except FileNotFoundError as exc:
        return fail(prog, f"no such file: {exc.filename}")
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130

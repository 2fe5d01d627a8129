"""The ``floats`` command: parse arguments, call the library, print. Nothing else lives here.

Every usage error (bad argument, bad file, bad config) prints one line
``floats <command>: error: <message>`` to stderr and exits with code 2, never a traceback.
Each command group registers itself in its own block below; the blocks only parse and print.
"""

from __future__ import annotations

import argparse
import sys

from floats import __version__
from floats.errors import FloatsError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit code 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _fail(prog: str, message: str) -> int:
    print(f"{prog}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


# --- fis (issue 2) --------------------------------------------------------------------------
def _register_fis(sub) -> None:
    pass  # filled in by the fuzzy-engine work


# --- end fis ---


# --- sail (issue 4) -------------------------------------------------------------------------
def _register_sail(sub) -> None:
    pass  # filled in by the controllers work


# --- end sail ---


# --- experiment: presets, run, status, export (issue 5) --------------------------------------
def _register_experiment(sub) -> None:
    pass  # filled in by the experiment-rig work


# --- end experiment ---


# --- analysis: report, reproduce (issue 6) ---------------------------------------------------
def _register_analysis(sub) -> None:
    pass  # filled in by the analysis work


# --- end analysis ---


# --- protocol: serve, control (issue 7) -----------------------------------------------------
def _register_protocol(sub) -> None:
    pass  # filled in by the protocol work


# --- end protocol ---


_REGISTRARS = (
    _register_fis,
    _register_sail,
    _register_experiment,
    _register_analysis,
    _register_protocol,
)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="floats",
        description="Type-1 vs interval type-2 fuzzy control of a sailing boat in noisy wind.",
    )
    parser.add_argument("--version", action="version", version=f"floats {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for register in _REGISTRARS:
        register(sub)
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
        return _fail(prog, str(exc))
    except FileNotFoundError as exc:
        return _fail(prog, f"no such file: {exc.filename}")
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``floats`` command: parse arguments, call the library, print. Nothing else lives here.

Every failure prints one line ``floats <command>: error: <message>`` to stderr, never a
traceback (unless ``floats --debug`` or ``FLOATS_DEBUG=1``), and exits with a documented code:
2 for bad input (an argument, a config, a file), 1 for a runtime failure (a full disk, a
damaged or read-only store, a lost Dask scheduler, a failed run), 130 when interrupted
(Ctrl-C), 143 when terminated (SIGTERM, handled like Ctrl-C), 141 when the reader of stdout
went away (``floats status DIR | head``) or stdout is closed (``>&-``).
Each command group lives in its own module of this package and registers itself with
``register(subparsers)``; the modules only parse and print.
"""

from __future__ import annotations

import os
import signal
import sys
import threading


def _interrupted_early(signum, frame):  # Ctrl-C (or SIGTERM) while the modules are imported
    term = signum == signal.SIGTERM
    os.write(2, b"floats: terminated\n" if term else b"floats: interrupted\n")
    os._exit(143 if term else 130)


if (threading.current_thread() is threading.main_thread()
        and "__mp_main__" not in sys.modules):  # not in a spawned child (Dask's workers
    # re-import the console script: they keep the SIGINT / SIGTERM their parent ignored)
    signal.signal(signal.SIGINT, _interrupted_early)  # main() puts Python's handler back
    signal.signal(signal.SIGTERM, _interrupted_early)

from floats._forkserver import one_blas_thread  # noqa: E402 - a leaf module

one_blas_thread()  # before numpy is imported: floats does no linear algebra

import argparse  # noqa: E402 - after the early Ctrl-C handler

from floats import __version__  # noqa: E402
from floats.errors import FloatsError, Terminated  # noqa: E402

from . import analysis, boatd, experiment, fis, fit, protocol, sail, view  # noqa: E402
from ._base import (  # noqa: E402
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_RUNTIME,
    EXIT_TERMINATED,
    EXIT_USAGE,
    Parser,
    debug_enabled,
    fail,
)

_GROUPS = (fis, sail, experiment, fit, analysis, protocol, boatd, view)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="floats",
        description="Type-1 vs interval type-2 fuzzy control of a sailing boat in noisy wind.",
        epilog="Exit codes: 0 ok, 1 runtime failure, 2 bad input, 130 interrupted, "
               "143 terminated (SIGTERM).",
    )
    parser.add_argument("--version", action="version", version=f"floats {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an error (also: FLOATS_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for group in _GROUPS:
        group.register(sub)
    return parser


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that Python's own flush at exit does
    not print a second error."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - stdout without a descriptor
        pass


class _ClosedStdout:
    """sys.stdout when the command was started with stdout closed (``floats status D >&-``):
    writing to it is a broken pipe (exit 141, as when the reader went away)."""

    encoding = "utf-8"
    errors = "strict"

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "stdout is closed")

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return False

    def fileno(self) -> int:
        return 1


def _standard_streams() -> None:
    """A standard descriptor (0, 1, 2) the command was started without is pointed at
    /dev/null, so that no file floats opens later (the store's database) takes its number
    and receives what is printed; a closed stdout then writes like a broken pipe."""
    closed = []
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            closed.append(fd)
    for fd in closed:
        try:
            null = os.open(os.devnull, os.O_RDONLY if fd == 0 else os.O_WRONLY)
            if null != fd:
                os.dup2(null, fd)
                os.close(null)
        except OSError:  # pragma: no cover - no /dev/null
            pass
    if 1 in closed or sys.stdout is None:
        sys.stdout = _ClosedStdout()
    if 2 in closed or sys.stderr is None:
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - for the life of the process


def _oserror_line(exc: OSError) -> str:
    what = exc.filename if exc.filename is not None else ""
    why = exc.strerror or str(exc)
    return f"{why}: {what}" if what else why


def _terminate(signum, frame):
    """SIGTERM is handled like Ctrl-C: a KeyboardInterrupt (``Terminated``) where it lands,
    so the same clean-up runs; ``floats run`` stops after its running batches."""
    raise Terminated


def console_main(argv: list[str] | None = None) -> int:
    """The ``floats`` console script (and ``python -m floats.cli``): :func:`main`, then the
    collector freezes what is left, so that the interpreter's exit frees it without a last
    pass over every object (0.045 -> 0.023 s after a report of the paper grid, measured):
    the process ends at once after its last line."""
    code = main(argv)
    import gc

    gc.freeze()
    return code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``floats`` console script. Each subcommand sets ``args.func``,
    a function ``(args) -> int`` that returns the exit code."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, _terminate)
    _standard_streams()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except KeyboardInterrupt as exc:
        return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    except BrokenPipeError:  # --help or --version into a closed pipe
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    if getattr(args, "func", None) is None:
        parser.print_help()
        return EXIT_USAGE
    prog = f"floats {args.command}"
    debug = debug_enabled(getattr(args, "debug", False))
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except KeyboardInterrupt as exc:
        if debug:
            raise
        hint = getattr(args, "resume_hint", None)
        term = isinstance(exc, Terminated)
        print(f"{prog}: {'terminated (SIGTERM)' if term else 'interrupted'}"
              + (f"; {hint}" if hint else ""), file=sys.stderr)
        return EXIT_TERMINATED if term else EXIT_INTERRUPTED
    except FloatsError as exc:
        if debug:
            raise
        return fail(prog, str(exc), getattr(exc, "exit_code", EXIT_USAGE))
    except FileNotFoundError as exc:
        if debug:
            raise
        return fail(prog, f"no such file: {exc.filename}")
    except RecursionError:
        if debug:
            raise
        return fail(prog, "an input file is nested too deeply (arrays or tables in arrays)")
    except MemoryError:
        if debug:
            raise
        return fail(prog, "out of memory (a smaller grid, batch size or fewer workers may fit)",
                    EXIT_RUNTIME)
    except OSError as exc:
        if debug:
            raise
        return fail(prog, _oserror_line(exc), EXIT_RUNTIME)
    except Exception as exc:  # noqa: BLE001 - a bug: one line unless --debug
        if debug:
            raise
        msg = " ".join(str(exc).split())[:300]
        return fail(prog, f"internal error: {type(exc).__name__}: {msg} (rerun with --debug "
                          "for the traceback, and please report it)", EXIT_RUNTIME)

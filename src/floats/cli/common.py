"""Options shared by the commands that sail: the world a run sails in and its controller."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from floats.errors import FloatsError

CONTROLLER_NAMES = ("t1", "it2", "pid")
# the most simulated time one command-line run may ask for: 1,000,000 steps of 0.1 s
MAX_TIME_LIMIT_S = 100_000.0


def _number(low: float, high: float | None = None, *, low_open: bool = False):
    """An argparse ``type``: a finite number in [low, high] (or (low, high] with low_open)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be a finite number, not {text!r}")
        if v < low or (low_open and v == low):
            raise argparse.ArgumentTypeError(f"must be {'>' if low_open else '>='} {low:g}, "
                                             f"not {text!r}")
        if high is not None and v > high:
            raise argparse.ArgumentTypeError(f"at most {high:g}, not {text!r}")
        return v

    return parse


def _fou_warning(spec) -> str | None:
    """A warning when the FOU exceeds the half-width of every input set: the IT2 sets then
    cover most of their universe and the boat usually steers poorly (or never finishes)."""
    if spec.fou <= 0 or spec.kind not in ("it2", "file"):
        return None
    from dataclasses import replace

    from floats.control import fuzzy_system_for

    try:
        system = fuzzy_system_for(replace(spec, fou=0.0))
    except FloatsError:
        return None  # reported when the run starts
    widths = []
    for var in system.inputs:
        for term in var.terms:
            mf = getattr(term.mf, "base", None) or getattr(term.mf, "upper", None) or term.mf
            params = getattr(mf, "params", ())
            if getattr(mf, "kind", "") == "gaussian":
                widths.append(3.0 * params[1])
            elif getattr(mf, "kind", "") == "piecewise":
                xs = [p[0] for p in mf.points]
                widths.append((xs[-1] - xs[0]) / 2.0)
            elif params:
                widths.append((params[-1] - params[0]) / 2.0)
    finite = [w for w in widths if math.isfinite(w) and w > 0]
    if finite and spec.fou > max(finite):
        return (f"--fou {spec.fou:g} is wider than the half-width of every input set (largest "
                f"{max(finite):g}): the IT2 sets cover their whole universe and the boat may "
                "steer poorly or not finish")
    return None


def controller_spec_from_args(args):
    """ControllerSpec from --controller (t1|it2|pid|FILE), --fou, --type-reduction. A system
    file is read (and its sizes checked) first, before the controllers are imported."""
    name = args.controller
    if name.strip().lower() in CONTROLLER_NAMES:
        kind, path = name.strip().lower(), None
    elif Path(name).is_file():
        kind, path = "file", name
    elif name.lower().endswith(".toml") or "/" in name or Path(name).exists():
        raise FloatsError(f"--controller: no such file: {name!r}" if not Path(name).exists()
                          else f"--controller: {name!r} is not a regular file")
    else:
        raise FloatsError(f"--controller: expected t1, it2, pid or a fuzzy system TOML file, "
                          f"got {name!r}")
    fou = 0.0 if args.fou is None else args.fou
    if kind in ("t1", "pid") and args.fou not in (None, 0.0):
        raise FloatsError(f"--fou: controller {kind!r} takes no FOU size (use --controller it2)")
    if path is not None:
        from floats.fuzzy.io import load_system

        try:
            load_system(path)
        except FloatsError as exc:
            raise FloatsError(f"--controller: {exc}") from None
    from floats.control import ControllerSpec

    spec = ControllerSpec(kind=kind, fou=fou, type_reduction=args.type_reduction,
                          system_path=path)
    warning = _fou_warning(spec)
    if warning:
        print(f"floats {getattr(args, 'command', 'sail')}: warning: {warning}", file=sys.stderr)
    return spec


def output_path(path: str | None, option: str) -> None:
    """Refuse an output file whose directory does not exist, before any work is done."""
    if path is None or path == "-":
        return
    parent = Path(path).expanduser().parent
    if not parent.is_dir():
        raise FloatsError(f"{option}: no such directory: {str(parent)!r} (for the output "
                          f"{path!r})")
    if Path(path).is_dir():
        raise FloatsError(f"{option}: {path!r} is a directory; give a file name")


def _course(text: str) -> str:
    """An argparse ``type`` for --course: a course file must be a regular file of at most a
    few MiB (a study name is checked when the course is built)."""
    if text.strip().lower().endswith(".toml"):
        import tomllib

        from floats.experiment.spec import read_bounded

        try:
            tomllib.loads(read_bounded(Path(text), "course").decode("utf-8", "replace"))
        except FloatsError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("course: ")) from None
        except RecursionError:
            raise argparse.ArgumentTypeError(f"{text}: nested too deeply") from None
        except tomllib.TOMLDecodeError:
            pass  # reported by the course reader, with the place
    return text


def add_world_options(p, seed_help: str = "wind seed (default 0)") -> None:
    """--course, --wind, --seed, --model, --time-limit: what a simulated run sails in."""
    p.add_argument("--course", default="single-25", type=_course,
                   help="study course name (single-0 ... double-100) or a course TOML file")
    p.add_argument("--wind", default="A", help="wind configuration A..I (default A)")
    p.add_argument("--seed", type=int, default=0, help=seed_help)
    p.add_argument("--model", choices=("tracksail", "dynamic"), default="tracksail")
    p.add_argument("--time-limit", type=_number(0.0, MAX_TIME_LIMIT_S, low_open=True),
                   default=600.0,
                   help="seconds of simulated time before a DNF (default 600, at most "
                        f"{MAX_TIME_LIMIT_S:g})")


def add_controller_options(p) -> None:
    """--controller, --fou, --type-reduction, --rate-hz (read by controller_spec_from_args)."""
    p.add_argument("--controller", default="t1",
                   help="t1, it2, pid, or a fuzzy system TOML file (default t1)")
    p.add_argument("--fou", type=_number(0.0), default=None,
                   help="FOU size for it2 (default 0)")
    p.add_argument("--type-reduction", default="exact",
                   help="IT2 type-reduction algorithm (default exact)")
    p.add_argument("--rate-hz", type=_number(0.0, 1000.0, low_open=True), default=1.0,
                   help="control rate (default 1 Hz)")

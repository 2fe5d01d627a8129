"""Options shared by the commands that sail: the world a run sails in and its controller."""

from __future__ import annotations

from floats.errors import FloatsError


def controller_spec_from_args(args):
    """ControllerSpec from --controller (t1|it2|pid|FILE), --fou, --type-reduction."""
    from pathlib import Path

    from floats.control import ControllerSpec

    name = args.controller
    if name in ("t1", "it2", "pid"):
        kind, path = name, None
    elif Path(name).is_file():
        kind, path = "file", name
    else:
        raise FloatsError(f"--controller: expected t1, it2, pid or a fuzzy system TOML file, "
                          f"got {name!r}")
    fou = 0.0 if args.fou is None else args.fou
    if kind in ("t1", "pid") and args.fou not in (None, 0.0):
        raise FloatsError(f"--fou: controller {kind!r} takes no FOU size (use --controller it2)")
    return ControllerSpec(kind=kind, fou=fou, type_reduction=args.type_reduction,
                          system_path=path)


def add_world_options(p, seed_help: str = "wind seed (default 0)") -> None:
    """--course, --wind, --seed, --model, --time-limit: what a simulated run sails in."""
    p.add_argument("--course", default="single-25",
                   help="study course name (single-0 ... double-100) or a course TOML file")
    p.add_argument("--wind", default="A", help="wind configuration A..I (default A)")
    p.add_argument("--seed", type=int, default=0, help=seed_help)
    p.add_argument("--model", choices=("tracksail", "dynamic"), default="tracksail")
    p.add_argument("--time-limit", type=float, default=600.0,
                   help="seconds of simulated time before a DNF (default 600)")


def add_controller_options(p) -> None:
    """--controller, --fou, --type-reduction, --rate-hz (read by controller_spec_from_args)."""
    p.add_argument("--controller", default="t1",
                   help="t1, it2, pid, or a fuzzy system TOML file (default t1)")
    p.add_argument("--fou", type=float, default=None, help="FOU size for it2 (default 0)")
    p.add_argument("--type-reduction", default="exact",
                   help="IT2 type-reduction algorithm (default exact)")
    p.add_argument("--rate-hz", type=float, default=1.0, help="control rate (default 1 Hz)")

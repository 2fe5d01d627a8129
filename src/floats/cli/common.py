"""Options shared by the commands that sail: the world a run sails in and its controller."""

from __future__ import annotations

from floats.errors import FloatsError


def parse_fou(text: str | None):
    """``--fou``: one number for every input (``20``) or a size per input (``e=20,de=10``)."""
    if text is None:
        return None
    text = text.strip()
    if "=" not in text:
        try:
            return float(text)
        except ValueError:
            raise FloatsError(f"--fou: expected a number or NAME=SIZE,... (e.g. e=20,de=10), "
                              f"got {text!r}") from None
    sizes = {}
    for part in (p.strip() for p in text.split(",")):
        name, sep, value = part.partition("=")
        name = name.strip()
        if not sep or not name:
            raise FloatsError(f"--fou: expected NAME=SIZE, got {part!r}")
        if name in sizes:
            raise FloatsError(f"--fou: {name!r} given twice")
        try:
            sizes[name] = float(value)
        except ValueError:
            raise FloatsError(f"--fou: not a number for {name!r}: {value.strip()!r}") from None
    return sizes


def controller_spec_from_args(args):
    """ControllerSpec from --controller (t1|it2|gt2|pid|FILE), --fou, --type-reduction,
    --design, --gain, --de, --zslices, --consequent-fou."""
    from pathlib import Path

    from floats.control import ControllerSpec
    from floats.control.episode import fou_is_zero, fuzzy_system_for

    name = args.controller
    if name in ("t1", "it2", "gt2", "pid"):
        kind, path = name, None
    elif Path(name).is_file():
        kind, path = "file", name
    else:
        raise FloatsError(f"--controller: expected t1, it2, gt2, pid or a fuzzy system TOML "
                          f"file, got {name!r}")
    zslices = getattr(args, "zslices", None)
    cfou = getattr(args, "consequent_fou", None)
    if zslices is not None and kind != "gt2":
        raise FloatsError(f"--zslices: only --controller gt2 takes zSlices (got {kind!r})")
    if cfou is not None and kind not in ("it2", "gt2"):
        raise FloatsError(f"--consequent-fou: only --controller it2 or gt2 (got {kind!r})")
    fou = parse_fou(args.fou)
    if kind in ("t1", "pid") and fou is not None and not fou_is_zero(
            fou if not isinstance(fou, dict) else tuple(fou.items())):
        raise FloatsError(f"--fou: controller {kind!r} takes no FOU size (use --controller it2)")
    if kind in ("pid", "file") and args.design is not None:
        raise FloatsError(f"--design: controller {kind!r} takes no design (t1, it2, gt2 do)")
    if kind == "pid" and args.gain is not None:
        raise FloatsError("--gain: controller 'pid' takes no gain (t1, it2 and files do)")
    if args.design is not None:
        from floats.control.designs import design_path

        try:
            design_path(args.design)  # a missing file is a usage error of --design, here
        except FloatsError as exc:
            raise FloatsError(f"--{exc}") from None
    try:
        spec = ControllerSpec(kind=kind, fou=0.0 if fou is None or kind in ("t1", "pid")
                              else fou, type_reduction=args.type_reduction, system_path=path,
                              design=args.design or "tuned",
                              gain=1.0 if args.gain is None else args.gain, de=args.de,
                              zslices=(4 if zslices is None else zslices) if kind == "gt2"
                              else 0,
                              consequent_fou=0.0 if cfou is None else cfou)
        fuzzy_system_for(spec)  # e.g. --fou q=20 for a system without input q: a usage error
        return spec
    except FloatsError as exc:
        field = str(exc).split(":", 1)[0]
        raise FloatsError(f"--{field.replace('_', '-')}: {str(exc).split(':', 1)[1].strip()}"
                          if field in ("fou", "gain", "design", "de", "zslices",
                                       "consequent_fou") else str(exc)) from None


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
                   help="t1, it2, gt2 (general type-2 zSlices), pid, or a fuzzy system TOML "
                        "file (default t1)")
    p.add_argument("--fou", default=None, metavar="S | NAME=S,...",
                   help="FOU size for it2 (default 0): one number for every input, or a size "
                        "per input, e.g. e=20,de=10")
    p.add_argument("--type-reduction", default="exact",
                   help="type-reduction (IT2) or defuzzification form (T1): ALG, FORM or "
                        "FORM:ALG (default exact)")
    p.add_argument("--design", default=None, metavar="NAME|FILE",
                   help="the T1 design of t1/it2: tuned (default), weaving, or a T1 system "
                        "TOML file (docs/designs.md)")
    p.add_argument("--gain", type=float, default=None, metavar="G",
                   help="scale the design's output (rudder change) by G > 0 (default 1)")
    p.add_argument("--de", choices=("error", "heading"), default="error",
                   help="de input: change of heading error per step (error, the study's; "
                        "default) or minus the change of heading (heading: no kick at a "
                        "waypoint switch)")
    p.add_argument("--zslices", type=int, default=None, metavar="K",
                   help="gt2: number of zSlices of the FOU (triangular secondary MF; "
                        "default 4; K = 1 is the it2 controller)")
    p.add_argument("--consequent-fou", type=float, default=None, metavar="C",
                   help="it2/gt2: move the output sets by up to C too (IT2 consequents)")
    p.add_argument("--rate-hz", type=float, default=1.0, help="control rate (default 1 Hz)")


def add_readings_option(p) -> None:
    """--readings: how the controller reads its sensors in a simulated run."""
    p.add_argument("--readings", choices=("exact", "tracksail"), default="exact",
                   help="exact sensor values (default), or what Tracksail's protocol gives: "
                        "whole-degree compass, waypoint bearing and wind angle, integer rudder "
                        "and sheet (the metric stays the true heading error)")

"""``floats fis eval | plot | import | export``: fuzzy systems as TOML (or MATLAB .fis) files."""

from __future__ import annotations

import sys

from floats.errors import FloatsError

from ._base import EXIT_USAGE, Parser


def register(sub) -> None:
    fis = sub.add_parser("fis", help="evaluate, plot, import or export a fuzzy system (TOML, "
                                     ".fis)",
                         description="Fuzzy systems as TOML files (format: docs/fuzzy-toml.md) "
                                     "or MATLAB .fis files (docs/fuzzy-fis.md).")
    fsub = fis.add_subparsers(dest="fis_command", metavar="SUBCOMMAND", parser_class=Parser)
    fis.set_defaults(func=lambda args: (fis.print_help(), EXIT_USAGE)[1])

    def common(p):
        p.add_argument("system", metavar="SYSTEM.toml", help="the fuzzy system (TOML or .fis)")
        p.add_argument("--fou", type=float, default=None, metavar="S",
                       help="make it IT2 first: move every input set by up to S units each way")
        p.add_argument("--consequent-fou", type=float, default=None, metavar="C",
                       help="IT2 consequents: move every output set by up to C units each way")
        p.add_argument("--zslices", type=int, default=None, metavar="K",
                       help="general type-2: the moved sets get K zSlices (triangular "
                            "secondary MF; needs --fou or --consequent-fou)")
        p.add_argument("--type-reduction", default=None, metavar="NAME",
                       help="ALG, FORM or FORM:ALG; ALG in exact, km, ekm, eiasc, nie_tan, "
                            "wu_mendel, bmm; FORM in centroid, centre_of_sets "
                            "(default: the system's)")

    ev = fsub.add_parser("eval", help="evaluate one input row or every row of a CSV",
                         description="Print the output (named after the output variable) and "
                                     "its type-reduced interval yl, yr for --input, or write a "
                                     "CSV with the added columns y, yl, yr for --csv.")
    common(ev)
    src = ev.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", metavar="NAME=V,...", help="one row, e.g. e=10,de=-2")
    src.add_argument("--csv", metavar="IN.csv", help="a CSV with a column per input")
    ev.add_argument("--out", metavar="OUT.csv", help="where --csv output goes (default stdout)")
    ev.set_defaults(func=_fis_eval)

    im = fsub.add_parser("import", help="convert a MATLAB .fis file to a floats TOML system",
                         description="Read a MATLAB Fuzzy Logic Toolbox .fis file (Mamdani "
                                     "type-1 or mamdanitype2) and write the floats TOML "
                                     "system (docs/fuzzy-fis.md).")
    im.add_argument("fis_file", metavar="FILE.fis", help="the MATLAB file")
    im.add_argument("--out", required=True, metavar="SYSTEM.toml", help="where to write")
    im.set_defaults(func=_fis_import)
    ex = fsub.add_parser("export", help="convert a floats system to a MATLAB .fis file",
                         description="Write a floats system (TOML or .fis) as a MATLAB .fis "
                                     "file (docs/fuzzy-fis.md).")
    ex.add_argument("system", metavar="SYSTEM.toml", help="the fuzzy system")
    ex.add_argument("--out", required=True, metavar="FILE.fis", help="where to write")
    ex.set_defaults(func=_fis_export)

    pl = fsub.add_parser("plot", help="PNG plots of the sets and the control surface",
                         description="Write sets_<variable>.png for every variable (IT2 "
                                     "footprints shaded) and surface.png for two inputs.")
    common(pl)
    pl.add_argument("--out", required=True, metavar="DIR", help="output directory")
    pl.set_defaults(func=_fis_plot)


def _fis_load(args):
    from floats.fuzzy import fou_shift, load_system, parse_type_reduction

    system = load_system(args.system)
    if args.zslices is not None and args.fou is None and args.consequent_fou is None:
        raise FloatsError("--zslices: needs --fou (or --consequent-fou): the slices are cuts "
                          "of a FOU")
    if args.fou is not None or args.consequent_fou is not None:
        cons = False if args.consequent_fou is None else args.consequent_fou
        if args.fou is None:
            system = fou_shift(system, {system.output.name: args.consequent_fou},
                               zslices=args.zslices)
        else:
            system = fou_shift(system, args.fou, consequents=cons, zslices=args.zslices)
    if args.type_reduction is not None:
        parse_type_reduction(args.type_reduction)  # fail early, one line
    return system


def _fis_number(text: str, where: str) -> float:
    import math

    try:
        v = float(text)
    except ValueError:
        raise FloatsError(f"{where}: not a number: {text!r}") from None
    if math.isnan(v):
        raise FloatsError(f"{where}: NaN is not an input value")
    return v


def _fis_eval(args) -> int:
    import csv
    import io

    system = _fis_load(args)
    names = system.input_names
    if args.input is not None:
        if args.out is not None:
            raise FloatsError("--out: only with --csv")
        given = {}
        for part in (p.strip() for p in args.input.split(",")):
            if "=" not in part:
                raise FloatsError(f"--input: expected NAME=VALUE, got {part!r}")
            k, v = (s.strip() for s in part.split("=", 1))
            if k not in names:
                raise FloatsError(f"--input: unknown input {k!r} (inputs: {', '.join(names)})")
            if k in given:
                raise FloatsError(f"--input: {k!r} given twice")
            given[k] = _fis_number(v, f"--input {k}")
        missing = [n for n in names if n not in given]
        if missing:
            raise FloatsError(f"--input: missing {', '.join(missing)} (inputs: {', '.join(names)})")
        r = system.evaluate([[given[n] for n in names]], args.type_reduction)
        print(f"{system.output.name} = {float(r.y[0])!r}")  # named after the output variable
        print(f"yl = {float(r.yl[0])!r}")  # the type-reduced interval (= the output for T1)
        print(f"yr = {float(r.yr[0])!r}")
        return 0
    try:
        with open(args.csv, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            data = list(reader)
    except FileNotFoundError:
        raise FloatsError(f"{args.csv}: no such file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise FloatsError(f"{args.csv}: cannot read CSV ({exc})") from None
    if not header:
        raise FloatsError(f"{args.csv}: empty file (expected a header row)")
    header = [h.strip() for h in header]
    cols = []
    for n in names:
        if n not in header:
            raise FloatsError(f"{args.csv}: missing column {n!r} (inputs: {', '.join(names)})")
        cols.append(header.index(n))
    for extra in ("y", "yl", "yr"):
        if extra in header:
            raise FloatsError(f"{args.csv}: already has a column {extra!r}")
    rows = []
    for line, row in enumerate(data, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise FloatsError(f"{args.csv}: line {line}: {len(row)} fields, header has "
                              f"{len(header)}")
        vals = [_fis_number(row[j].strip(), f"{args.csv}: line {line}, column {names[i]!r}")
                for i, j in enumerate(cols)]
        rows.append((row, vals))

    import numpy as np  # (here: every floats command imports this module)

    x = np.array([v for _, v in rows], dtype=float).reshape(len(rows), len(names))
    r = system.evaluate(x, args.type_reduction)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header + ["y", "yl", "yr"])
    for i, (row, _) in enumerate(rows):
        w.writerow(row + [repr(float(r.y[i])), repr(float(r.yl[i])), repr(float(r.yr[i]))])
    if args.out:
        try:
            with open(args.out, "w", encoding="utf-8", newline="") as fh:
                fh.write(buf.getvalue())
        except OSError as exc:
            raise FloatsError(f"--out: cannot write {args.out} ({exc})") from None
        print(f"wrote {len(rows)} rows to {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(buf.getvalue())
    return 0


def _fis_plot(args) -> int:
    from floats.fuzzy.plot import plot_system

    system = _fis_load(args)
    for p in plot_system(system, args.out, type_reduction=args.type_reduction):
        print(p)
    return 0


def _fis_import(args) -> int:
    from floats.fuzzy import save_system
    from floats.fuzzy.fis import load_fis

    system = load_fis(args.fis_file)
    try:
        save_system(system, args.out)
    except OSError as exc:
        raise FloatsError(f"--out: cannot write {args.out} ({exc})") from None
    kind = "IT2" if system.is_type2 else "T1"
    print(f"wrote {args.out}: {kind}, {len(system.inputs)} inputs, {len(system.rules)} rules",
          file=sys.stderr)
    return 0


def _fis_export(args) -> int:
    from floats.fuzzy import load_system
    from floats.fuzzy.fis import dumps_fis

    system = load_system(args.system)
    text = dumps_fis(system)  # every problem is raised before anything is written
    try:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise FloatsError(f"--out: cannot write {args.out} ({exc})") from None
    print(f"wrote {args.out}", file=sys.stderr)
    return 0

"""The ``floats`` command: parse arguments, call the library, print. Nothing else lives here.

Every usage error (bad argument, bad file, bad config) prints one line
``floats <command>: error: <message>`` to stderr and exits with code 2, never a traceback.
Each command group registers itself in its own block below; the blocks only parse and print.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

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
    fis = sub.add_parser("fis", help="evaluate or plot a fuzzy system (TOML)",
                         description="Fuzzy systems as TOML files (format: docs/fuzzy-toml.md).")
    fsub = fis.add_subparsers(dest="fis_command", metavar="SUBCOMMAND", parser_class=_Parser)
    fis.set_defaults(func=lambda args: (fis.print_help(), EXIT_USAGE)[1])

    def common(p):
        p.add_argument("system", metavar="SYSTEM.toml", help="the fuzzy system")
        p.add_argument("--fou", type=float, default=None, metavar="S",
                       help="make it IT2 first: move every input set by up to S units each way")
        p.add_argument("--type-reduction", default=None, metavar="NAME",
                       help="ALG, FORM or FORM:ALG; ALG in exact, km, ekm, eiasc, nie_tan, "
                            "wu_mendel, bmm; FORM in centroid, centre_of_sets "
                            "(default: the system's)")

    ev = fsub.add_parser("eval", help="evaluate one input row or every row of a CSV",
                         description="Print y, yl, yr for --input, or write a CSV with the "
                                     "added columns y, yl, yr for --csv.")
    common(ev)
    src = ev.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", metavar="NAME=V,...", help="one row, e.g. e=10,de=-2")
    src.add_argument("--csv", metavar="IN.csv", help="a CSV with a column per input")
    ev.add_argument("--out", metavar="OUT.csv", help="where --csv output goes (default stdout)")
    ev.set_defaults(func=_fis_eval)

    pl = fsub.add_parser("plot", help="PNG plots of the sets and the control surface",
                         description="Write sets_<variable>.png for every variable (IT2 "
                                     "footprints shaded) and surface.png for two inputs.")
    common(pl)
    pl.add_argument("--out", required=True, metavar="DIR", help="output directory")
    pl.set_defaults(func=_fis_plot)


def _fis_load(args):
    from floats.fuzzy import fou_shift, load_system, parse_type_reduction

    system = load_system(args.system)
    if args.fou is not None:
        system = fou_shift(system, args.fou)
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
        print(f"y = {float(r.y[0])!r}")
        print(f"yl = {float(r.yl[0])!r}")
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
    import numpy as np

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


# --- end fis ---


# --- sail (issue 4) -------------------------------------------------------------------------
def _controller_spec_from_args(args):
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


def _add_world_options(p, seed_help: str = "wind seed (default 0)") -> None:
    """--course, --wind, --seed, --model, --time-limit: what a simulated run sails in."""
    p.add_argument("--course", default="single-25",
                   help="study course name (single-0 ... double-100) or a course TOML file")
    p.add_argument("--wind", default="A", help="wind configuration A..I (default A)")
    p.add_argument("--seed", type=int, default=0, help=seed_help)
    p.add_argument("--model", choices=("tracksail", "dynamic"), default="tracksail")
    p.add_argument("--time-limit", type=float, default=600.0,
                   help="seconds of simulated time before a DNF (default 600)")


def _add_controller_options(p) -> None:
    """--controller, --fou, --type-reduction, --rate-hz (read by _controller_spec_from_args)."""
    p.add_argument("--controller", default="t1",
                   help="t1, it2, pid, or a fuzzy system TOML file (default t1)")
    p.add_argument("--fou", type=float, default=None, help="FOU size for it2 (default 0)")
    p.add_argument("--type-reduction", default="exact",
                   help="IT2 type-reduction algorithm (default exact)")
    p.add_argument("--rate-hz", type=float, default=1.0, help="control rate (default 1 Hz)")


def _cmd_sail(args) -> int:
    import json

    from floats.control import TRACE_FIELDS, RunSetup, simulate
    from floats.sim import get_course, get_wind

    spec = _controller_spec_from_args(args)
    course = get_course(args.course)
    wind = get_wind(args.wind)
    (result,) = simulate(spec, [RunSetup(course, wind, args.seed)], model=args.model,
                         rate_hz=args.rate_hz, time_limit_s=args.time_limit,
                         keep_trace=bool(args.plot or args.trace))
    params = {"course": course.name, "wind": wind.name, "controller": spec.kind,
              "fou": spec.fou, "type_reduction": spec.type_reduction, "seed": args.seed,
              "model": args.model, "rate_hz": args.rate_hz, "time_limit_s": args.time_limit}
    if spec.system_path:
        params["system_path"] = spec.system_path
    if args.trace:
        import csv

        with open(args.trace, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(TRACE_FIELDS)
            cols = [result.trace[f] for f in TRACE_FIELDS]
            for row in zip(*cols):
                w.writerow([f"{v:.10g}" for v in row])
    if args.plot:
        from floats.analysis.course_plot import plot_run

        tr = result.trace
        title = (f"{course.name}, wind {wind.name}, {spec.label}, seed {args.seed}: "
                 f"RMSE {result.rmse_deg:.2f}°" + ("" if result.finished else " (DNF)"))
        plot_run(args.plot, course, [(spec.label, tr["x_m"], tr["y_m"])], title=title,
                 wind_from_deg=float(np.mean(tr["wind_dir_deg"])) if len(tr["time_s"]) else None)
    if args.json:
        print(json.dumps({**result.metrics(), **params}))
        return 0
    fou = f" FOU {spec.fou:g} ({spec.type_reduction})" if spec.kind == "it2" else ""
    print(f"{course.name}, wind {wind.name}, controller {spec.kind}{fou}, seed {args.seed}, "
          f"{args.model} boat, {args.rate_hz:g} Hz")
    print(f"RMSE of heading error: {result.rmse_deg:.4f} deg")
    if result.finished:
        print(f"finished: yes, at {result.finish_time_s:.1f} s")
    else:
        print(f"finished: no (DNF at the {args.time_limit:g} s time limit)")
    print(f"distance sailed: {result.distance_m:.1f} m")
    print(f"mean cross-track error: {result.mean_cross_track_m:.2f} m")
    print(f"rudder effort: {result.rudder_effort_deg:.2f} deg per control step")
    if args.trace:
        print(f"trace: {args.trace}")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def _register_sail(sub) -> None:
    p = sub.add_parser("sail", help="sail one run and print its RMSE and metrics",
                       description="Sail one run: a controller on a course in a wind "
                                   "configuration, and print the RMSE of the heading error.")
    _add_world_options(p)
    _add_controller_options(p)
    p.add_argument("--plot", metavar="PNG", help="write the course plot here")
    p.add_argument("--trace", metavar="CSV", help="write one row per control step here")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=_cmd_sail)


# --- end sail ---


# --- experiment: presets, run, status, export (issue 5) --------------------------------------
def _exp_cmd_presets(args) -> int:
    from floats.experiment.spec import preset_info, preset_names, preset_text

    if args.action == "show":
        if not args.name:
            raise FloatsError(f"NAME: which preset to show ({', '.join(preset_names())})")
        sys.stdout.write(preset_text(args.name))
        return 0
    if args.name:
        raise FloatsError(f"{args.name}: unexpected argument (did you mean `presets show`?)")
    for name in preset_names():
        info = preset_info(name)
        print(f"{name:<10} {info['runs']:>6} runs  {info['description']}")
    return 0


def _exp_cmd_run(args) -> int:
    from floats.experiment.progress import ProgressReporter
    from floats.experiment.runner import run_experiment
    from floats.experiment.spec import load_preset, load_spec

    if args.config and args.preset:
        raise FloatsError("--preset: give either CONFIG.toml or --preset, not both")
    spec = None  # neither: resume the experiment stored in --out
    if args.preset:
        spec = load_preset(args.preset)
    elif args.config:
        spec = load_spec(args.config)
    reporter = ProgressReporter(sys.stderr, enabled=not args.quiet)
    try:
        s = run_experiment(spec, args.out, executor=args.executor, workers=args.workers,
                           scheduler=args.scheduler, batch_size=args.batch_size, add=args.add,
                           retry_failed=args.retry_failed, progress=reporter)
    finally:
        reporter.close()
    for w in s.warnings:
        print(f"floats run: warning: {w}", file=sys.stderr)
    speed = s.simulated_s / s.wall_time_s if s.wall_time_s > 0 else float("nan")
    print(f"{s.name}: sailed {s.written} runs ({s.failed} failed) in {s.wall_time_s:.1f} s, "
          f"{s.runs_per_s:.1f} runs/s, {speed:.0f} simulated s per wall s; "
          f"{s.already + s.written}/{s.total} runs stored in {s.exp_dir}")
    if s.interrupted:
        print(f"floats run: interrupted; {s.total - s.already - s.written} runs missing, "
              "rerun the same command to resume", file=sys.stderr)
        return 130
    if s.failed:
        print(f"floats run: {s.failed} runs failed (errors in the store: "
              f"`floats status {s.exp_dir}`)", file=sys.stderr)
        return 1
    return 0


def _exp_cmd_status(args) -> int:
    import json

    from floats.experiment.store import status

    st = status(args.dir)
    if args.json:
        print(json.dumps(st, indent=2, sort_keys=True))
        return 0
    print(f"experiment {st['experiment']!r} in {args.dir}")
    for k in ("total", "done", "failed", "missing"):
        print(f"  {k:<8} {st[k]:>7}")
    print(f"  {'traces':<8} {st['traces']:>7}")
    width = max([len(label) for label in st["by_controller"]] + [8])
    for label, c in st["by_controller"].items():
        print(f"  {label:<{width}} {c['done']:>6} done {c['failed']:>5} failed "
              f"{c['missing']:>6} missing")
    if st["first_error"]:
        print(f"  first error: {st['first_error']}")
    return 0


def _exp_cmd_export(args) -> int:
    from floats.experiment.export import export_runs

    where = export_runs(args.dir, args.format, args.output)
    if where != "-":
        print(where)
    return 0


def _register_experiment(sub) -> None:
    p = sub.add_parser("presets", help="list the built-in experiment grids, or show one's TOML")
    p.add_argument("action", nargs="?", choices=("list", "show"), default="list")
    p.add_argument("name", nargs="?", help="preset to show (paper, smoke)")
    p.set_defaults(func=_exp_cmd_presets)

    p = sub.add_parser("run", help="run (or resume) an experiment grid into a directory")
    p.add_argument("config", nargs="?", metavar="CONFIG.toml",
                   help="grid TOML (see `floats presets show paper`); omit to resume --out")
    p.add_argument("--preset", metavar="NAME", help="a built-in grid instead of CONFIG.toml")
    p.add_argument("--out", required=True, metavar="DIR", help="experiment directory (store)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler, tcp://HOST:PORT")
    p.add_argument("--batch-size", type=int, metavar="N", help="runs per batch (0 = automatic)")
    p.add_argument("--add", action="store_true",
                   help="extend the experiment in DIR with this grid's controllers/courses/...")
    p.add_argument("--retry-failed", action="store_true", help="sail failed runs again")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_exp_cmd_run)

    p = sub.add_parser("status", help="counts of an experiment's runs by status")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_exp_cmd_status)

    p = sub.add_parser("export", help="write an experiment's runs as CSV or Parquet")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--format", choices=("csv", "parquet"), default="csv")
    p.add_argument("--output", "-o", metavar="FILE",
                   help="output file (default DIR/runs.FORMAT; '-' = stdout for CSV)")
    p.set_defaults(func=_exp_cmd_export)


# --- end experiment ---


# --- analysis: report, reproduce (issue 6) ---------------------------------------------------
def _analysis_options(p) -> None:
    p.add_argument("--fou", type=float, metavar="F",
                   help="FOU size of the fixed-FOU table and figure (default: the most often best)")
    p.add_argument("--alpha", type=float, default=0.0005, metavar="A",
                   help="significance threshold on one-sided p (default 0.0005)")
    p.add_argument("--test", choices=("ranksum", "signedrank"), default="ranksum",
                   help="test behind verdicts, markers and summary (both are always tabled)")
    p.add_argument("--dnf", choices=("worst", "rmse"), default="worst",
                   help="DNF runs in the tests: rank worst (default) or by sailed-part RMSE")


def _analysis_cmd_report(args) -> int:
    from floats.analysis.report import build_report

    rep = build_report(args.dir, fou=args.fou, alpha=args.alpha, test=args.test, dnf=args.dnf)
    print(f"report: {rep.index}")
    return 0


def _analysis_cmd_reproduce(args) -> int:
    from floats.analysis.report import reproduce
    from floats.experiment.progress import ProgressReporter

    reporter = ProgressReporter(sys.stderr, enabled=not args.quiet)
    try:
        run, rep = reproduce(args.out, preset=args.preset, executor=args.executor,
                             workers=args.workers, scheduler=args.scheduler, progress=reporter,
                             fou=args.fou, alpha=args.alpha, test=args.test, dnf=args.dnf)
    finally:
        reporter.close()
    if rep is None:
        print("floats reproduce: interrupted; rerun the same command to resume",
              file=sys.stderr)
        return 130
    print(f"{run.name}: {run.already + run.written}/{run.total} runs stored in {run.exp_dir}"
          + (f" ({run.failed} failed this session)" if run.failed else ""))
    print(f"report: {rep.index}")
    return 0


def _register_analysis(sub) -> None:
    p = sub.add_parser("report", help="statistics, tables, figures and the HTML report of DIR")
    p.add_argument("dir", metavar="DIR", help="experiment directory (from `floats run`)")
    _analysis_options(p)
    p.set_defaults(func=_analysis_cmd_report)

    p = sub.add_parser("reproduce", help="run the study (the `paper` preset), then its report")
    p.add_argument("--out", default="floats-paper", metavar="DIR",
                   help="experiment directory (default ./floats-paper); rerun to resume")
    p.add_argument("--preset", default="paper", metavar="NAME",
                   help="preset grid to run (default paper; smoke for a quick check)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: cores)")
    p.add_argument("--scheduler", metavar="ADDR", help="dask scheduler, tcp://HOST:PORT")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    _analysis_options(p)
    p.set_defaults(func=_analysis_cmd_reproduce)


# --- end analysis ---


# --- protocol: serve, control (issue 7) -----------------------------------------------------
def _protocol_in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _cmd_serve(args) -> int:
    import json

    from floats.protocol.server import serve
    from floats.protocol.simboat import ServeConfig

    if args.host in ("", "0.0.0.0", "::"):
        print(f"floats serve: warning: listening on {args.host or 'all interfaces'}: any host "
              "that can reach this machine can steer the boat", file=sys.stderr)
    config = ServeConfig(course=args.course, wind=args.wind, seed=args.seed, model=args.model,
                         speed=args.speed, time_limit_s=args.time_limit, start=args.start,
                         on_end=args.on_end, log_path=args.log)

    def announce(host, port):
        print(f"floats serve: listening on {host}:{port} ({config.course}, wind {config.wind}, "
              f"seed {config.seed}, {config.model} boat, speed x{config.speed:g})",
              file=sys.stderr, flush=True)

    def report(summary):
        print(json.dumps(summary), flush=True)

    def _terminate(signum, frame):  # SIGTERM: end like Ctrl-C (the run's log and summary kept)
        raise KeyboardInterrupt

    import signal

    if _protocol_in_main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    try:
        serve(config, args.host, args.port, linger_s=args.linger,
              extensions=not args.tracksail_only, announce=announce, report=report)
    except RuntimeError as exc:
        print(f"floats serve: {exc}", file=sys.stderr)
        return 1
    return 0


def _cmd_control(args) -> int:
    import json

    from floats.protocol.client import ControlConfig, run_control

    spec = _controller_spec_from_args(args)
    config = ControlConfig(host=args.host, port=args.port, controller=spec, rate_hz=args.rate_hz,
                           trace_path=args.trace, time_limit_s=args.time_limit,
                           no_go_deg=args.no_go, bearing=args.bearing, timeout_s=args.timeout,
                           retries=args.retries, connect_wait_s=args.connect_wait,
                           stall_s=args.stall_timeout)
    result = run_control(config)
    if args.json:
        print(json.dumps(result.metrics()))
    else:
        fou = f" FOU {spec.fou:g} ({spec.type_reduction})" if spec.kind == "it2" else ""
        print(f"controller {spec.kind}{fou} on {args.host}:{args.port}, {args.rate_hz:g} Hz, "
              f"{result.clock} clock, bearing from {args.bearing}")
        print(f"RMSE of heading error: {result.rmse_deg:.4f} deg over {result.n_steps} steps")
        if result.finished:
            print(f"finished: yes, at {result.finish_time_s:.1f} s")
        else:
            print("finished: no" + (" (DNF)" if result.dnf else ""))
        print(f"distance sailed (from the GPS fixes): {result.distance_m:.1f} m")
        print(f"mean cross-track error: {result.mean_cross_track_m:.2f} m")
        print(f"rudder effort: {result.rudder_effort_deg:.2f} deg per control step")
        if args.trace:
            print(f"trace: {args.trace}")
    if result.error is not None:
        where = f"; log kept in {args.trace}" if args.trace else ""
        print(f"floats control: stopped after {result.n_steps} control steps: "
              f"{result.error}{where}", file=sys.stderr)
        return 1
    return 0


def _register_protocol(sub) -> None:
    p = sub.add_parser("serve", help="serve one simulated boat over Tracksail's TCP protocol",
                       description="Simulate one boat and serve it over TCP with Tracksail's "
                                   "commands (docs/protocol.md), in wall-clock time or --speed "
                                   "times faster. Logs each run; prints one JSON line per run.")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=5555, help="TCP port (default 5555; 0 = any)")
    _add_world_options(p, seed_help="wind seed of the first run (default 0)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="times faster than real time (default 1, Tracksail's pace)")
    p.add_argument("--log", metavar="CSV",
                   help="trace of each run, one row per simulated second (run k > 1: "
                        "CSV stem + .runK)")
    p.add_argument("--start", choices=("connect", "now"), default="connect",
                   help="start a run's clock at the first connection (default) or at once")
    p.add_argument("--on-end", choices=("exit", "wait"), default="exit",
                   help="when a run ends: exit once the clients have left (default), or wait "
                        "for them to leave and start a new run (seed + 1)")
    p.add_argument("--linger", type=float, default=5.0,
                   help="with --on-end exit: wall seconds the final state stays served to "
                        "connected clients (default 5)")
    p.add_argument("--tracksail-only", action="store_true",
                   help="answer floats' extension commands (time, status, speed, wind_speed, "
                        "rudder) with ERROR-4, as real Tracksail does")
    p.set_defaults(func=_cmd_serve)

    p = sub.add_parser("control", help="steer a boat on a Tracksail(-compatible) server",
                       description="Run a floats rudder controller against a TCP server speaking "
                                   "Tracksail's protocol (floats serve, or Tracksail itself), "
                                   "using only Tracksail's own commands.")
    p.add_argument("--host", default="127.0.0.1", help="server address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=5555, help="server port (default 5555)")
    _add_controller_options(p)
    p.add_argument("--bearing", choices=("waypointdir", "position"), default="waypointdir",
                   help="desired heading from Tracksail's integer waypointdir (default) or from "
                        "the GPS fix and waypoint coordinates at full precision")
    p.add_argument("--no-go", type=float, default=0.0,
                   help="no-go half-angle for tacking, degrees (0 = sail at the waypoint; "
                        "45 suits the dynamic boat)")
    p.add_argument("--time-limit", type=float, default=900.0,
                   help="give up (DNF) after this many seconds on the client's clock "
                        "(default 900)")
    p.add_argument("--trace", metavar="CSV", help="the client's log, one row per control step")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--timeout", type=float, default=5.0,
                   help="seconds to wait for a reply before reconnecting (default 5)")
    p.add_argument("--retries", type=int, default=3,
                   help="retries per request after a lost connection or a garbage reply "
                        "(default 3)")
    p.add_argument("--connect-wait", type=float, default=10.0,
                   help="seconds to keep trying to connect at the start (default 10)")
    p.add_argument("--stall-timeout", type=float, default=30.0,
                   help="give up if the server's clock (get time) stands still this many wall "
                        "seconds while sailing (default 30)")
    p.set_defaults(func=_cmd_control)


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

"""``floats sail``: one run, its RMSE and metrics."""

from __future__ import annotations

from .common import (
    add_controller_options,
    add_readings_option,
    add_world_options,
    controller_spec_from_args,
    output_path,
)


def _cmd_sail(args) -> int:
    import json

    from floats.control import TRACE_FIELDS, RunSetup, simulate
    from floats.control.episode import check_no_go
    from floats.sim import get_course, get_wind

    output_path(args.plot, "--plot")
    output_path(args.trace, "--trace")
    check_no_go(args.no_go, "--no-go")
    spec = controller_spec_from_args(args)
    course = get_course(args.course)
    wind = get_wind(args.wind)
    _compile_first(spec, args.model)
    (result,) = simulate(spec, [RunSetup(course, wind, args.seed)], model=args.model,
                         rate_hz=args.rate_hz, time_limit_s=args.time_limit,
                         keep_trace=bool(args.plot or args.trace), readings=args.readings,
                         no_go_deg=args.no_go)
    params = {"course": course.name, "wind": wind.name, "controller": spec.kind,
              "fou": dict(spec.fou) if isinstance(spec.fou, tuple) else spec.fou,
              "type_reduction": spec.type_reduction, "seed": args.seed,
              "model": args.model, "rate_hz": args.rate_hz, "time_limit_s": args.time_limit,
              "design": spec.design if spec.kind in ("t1", "it2") else None,
              "gain": spec.gain, "de": spec.de, "readings": args.readings,
              "no_go_deg": args.no_go,
              "observed_rmse_deg": result.observed_rmse_deg}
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
        import numpy as np

        from floats.analysis.course_plot import plot_run

        tr = result.trace
        title = (f"{course.name}, wind {wind.name}, {spec.label}, seed {args.seed}: "
                 f"RMSE {result.rmse_deg:.2f}°" + ("" if result.finished else " (DNF)"))
        plot_run(args.plot, course, [(spec.label, tr["x_m"], tr["y_m"])], title=title,
                 wind_from_deg=float(np.mean(tr["wind_dir_deg"])) if len(tr["time_s"]) else None)
    if args.json:
        print(json.dumps({**result.metrics(), **params}))
        return 0
    print(f"{course.name}, wind {wind.name}, controller {spec.label}"
          + (f" ({spec.type_reduction})" if spec.kind == "it2" else "")
          + f", seed {args.seed}, {args.model} boat, {args.rate_hz:g} Hz, "
          f"{args.readings} readings")
    print(f"RMSE of heading error: {result.rmse_deg:.4f} deg")
    if args.readings != "exact":
        print(f"RMSE of the heading error as the controller saw it: "
              f"{result.observed_rmse_deg:.4f} deg")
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


def _compile_first(spec, model: str) -> None:
    """On a first run (numba's cache lacks the kernels this run needs) say so and compile
    them before the boat sails, on two processes (`floats warm` compiles them ahead;
    floats.control._firstrun)."""
    import sys

    from floats.control._firstrun import COMPILING, compile_first, uses_study_variant
    from floats.experiment.progress import kernels_cached
    from floats.experiment.runner import engine_needs

    def say(line):
        print(f"floats sail: {line}", file=sys.stderr, flush=True)

    if not compile_first([spec.kind], model, say=say, study=uses_study_variant(spec)):
        # the engine's other variants (another type-reduction, centre of sets, general
        # type-2) compile when the run first calls them
        general, slices = engine_needs(type("_Grid", (), {"controllers": (spec,)})())
        if (general or slices) and kernels_cached(general, slices) is False:
            say(COMPILING)


def register(sub) -> None:
    p = sub.add_parser("sail", help="sail one run and print its RMSE and metrics",
                       description="Sail one run: a controller on a course in a wind "
                                   "configuration, and print the RMSE of the heading error.")
    add_world_options(p)
    add_controller_options(p)
    add_readings_option(p)
    p.add_argument("--no-go", type=float, default=None, metavar="DEG",
                   help="tack when the waypoint lies within DEG of the wind, as floats control "
                        "--no-go (default: the model's, 0 for the Tracksail boat, 45 for the "
                        "dynamic one)")
    p.add_argument("--plot", metavar="PNG", help="write the course plot here")
    p.add_argument("--trace", metavar="CSV", help="write one row per control step here")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=_cmd_sail)

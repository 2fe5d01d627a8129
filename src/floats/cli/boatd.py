"""``floats boatd`` (the boatd daemon with floats' simulated boat as its driver) and
``floats control --boatd`` (floats' controllers as a boatd behaviour): docs/boatd.md."""

from __future__ import annotations

import sys

from floats.errors import FloatsError

from ._base import EXIT_RUNTIME, fail
from .common import MAX_TIME_LIMIT_S, _course, _number, controller_spec_from_args

TCP_DEFAULTS = {"host": "127.0.0.1", "port": 5555, "bearing": "waypointdir"}
# floats.protocol.boatd.DEFAULT_URL (tests/protocol/test_boatd.py pins them equal), not
# imported: every floats command builds this parser, and that import pulls in the whole
# protocol package and urllib (0.1-0.2 s of CPU before, say, `floats report` starts)
DEFAULT_URL = "http://127.0.0.1:2222"


def add_control_options(p) -> None:
    """The options ``floats control`` takes for boatd (next to Tracksail's TCP ones)."""
    p.add_argument("--boatd", nargs="?", const=DEFAULT_URL, default=None, metavar="URL",
                   help=f"steer through a boatd daemon's HTTP API instead of Tracksail's TCP "
                        f"protocol (URL default {DEFAULT_URL}; docs/boatd.md)")
    p.add_argument("--course", default=None, type=_course,
                   help="with --boatd: the waypoints, a study course or a course TOML file "
                        "(default: boatd's own waypoints)")
    p.add_argument("--readings", choices=("exact", "tracksail"), default=None,
                   help="with --boatd: boatd's readings as they are (exact, default), or "
                        "rounded as Tracksail's protocol gives them, with an integer rudder "
                        "and sheet")


def control(args) -> int | None:
    """``floats control`` with ``--boatd``: run it and return the exit code; None without
    ``--boatd`` (then ``floats control`` speaks Tracksail's protocol)."""
    if args.boatd is None:
        for name in ("course", "readings"):
            if getattr(args, name) is not None:
                raise FloatsError(f"--{name}: only with --boatd (a Tracksail server sets the "
                                  "course and gives integer readings)")
        return None
    for name, default in TCP_DEFAULTS.items():
        if getattr(args, name) != default:
            raise FloatsError(f"--{name}: not with --boatd (Tracksail's TCP protocol only; "
                              "give boatd's address as --boatd http://HOST:PORT)")
    import json

    from floats.protocol.boatd import BoatdControlConfig, run_boatd_control

    spec = controller_spec_from_args(args)
    config = BoatdControlConfig(url=args.boatd, controller=spec, rate_hz=args.rate_hz,
                                readings=args.readings or "exact", course=args.course,
                                trace_path=args.trace, time_limit_s=args.time_limit,
                                no_go_deg=args.no_go, timeout_s=args.timeout,
                                retries=args.retries, connect_wait_s=args.connect_wait,
                                stall_s=args.stall_timeout)
    import signal
    import threading

    def _terminate(signum, frame):  # SIGTERM (boatd ends its behaviours so): centre, stop
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    result = run_boatd_control(config)
    if args.json:  # as over TCP: the result object, its error field set on trouble
        print(json.dumps(result.metrics()))
    elif result.connected:
        from .protocol import print_control_summary

        print_control_summary(result, spec, f"through boatd at {config.url}, {args.rate_hz:g} Hz, "
                              f"{result.clock} clock, {config.readings} readings, waypoints from "
                              f"{result.params.get('waypoints', '?')}", args.trace)
    if result.error is not None:
        where = f" after {result.n_steps} control steps" if result.n_steps else ""
        kept = f"; trace kept in {args.trace}" if args.trace and result.connected else ""
        return fail("floats control", f"stopped{where}: {result.error}{kept}", EXIT_RUNTIME)
    return 0


def _cmd_boatd(args) -> int:
    import json
    import logging
    import signal
    import tempfile
    import threading

    from floats.protocol.boatd_launch import (
        BoatdUnavailable,
        boatd_unavailable,
        check_config,
        run_boatd,
        write_config,
    )

    world = {"course": args.course, "wind": args.wind, "seed": args.seed, "model": args.model,
             "time_limit_s": args.time_limit, "speed": args.speed, "start": args.start,
             "log": args.log, "sync_s": args.sync}
    if args.config is not None:
        given = [f"--{k.replace('_s', '').replace('_', '-')}" for k, v in world.items()
                 if v is not None] + (["--write-config"] if args.write_config else [])
        if args.port is not None or args.host is not None:
            given.append("--port/--host")
        if given:
            raise FloatsError(f"{given[0]}: not with --config (the YAML says it)")
    if args.write_config is None:
        reason = boatd_unavailable()
        if reason:
            raise BoatdUnavailable(reason)
    defaults = {"course": "single-25", "wind": "A", "seed": 0, "model": "tracksail",
                "time_limit_s": 600.0, "speed": 1.0, "start": "command"}
    world = {k: (defaults.get(k) if v is None else v) for k, v in world.items()}
    if world["sync_s"] is not None and world["sync_s"] <= 0:
        world["sync_s"] = None  # --sync 0: off
    host = args.host or "127.0.0.1"
    port = 2222 if args.port is None else args.port
    if not 1 <= port <= 65535:
        raise FloatsError(f"--port: must be in 1..65535, got {port}")
    from floats.protocol.boatd_launch import DriverConfig

    try:  # the driver's settings, named as this command's options
        DriverConfig(**{k: v for k, v in world.items()})
    except FloatsError as exc:
        key, _, msg = str(exc).partition(": ")
        key = key.removeprefix("floats.")
        opt = {"time_limit_s": "time-limit", "sync_s": "sync"}.get(key, key)
        raise FloatsError(f"--{opt}: {msg}") from None
    if args.write_config is not None:
        path = write_config(args.write_config, host=host, port=port, **world)
        print(path)
        return 0
    if host in ("", "0.0.0.0", "::"):
        print(f"floats boatd: warning: listening on {host or 'all interfaces'}: any host that "
              "can reach this machine can steer the boat", file=sys.stderr)

    # boatd logs at DEBUG level to stderr (every request); INFO unless --verbose. Set first:
    # boatd's own logging.basicConfig then changes nothing. Numba's compiler logs stay quiet.
    logging.basicConfig(format="[%(asctime)s] %(levelname)-8s %(message)s",
                        datefmt="%Y-%m-%d %H:%M:%S",
                        level=logging.DEBUG if args.verbose else logging.INFO)
    logging.getLogger("numba").setLevel(logging.WARNING)

    def _terminate(signum, frame):  # SIGTERM: stop like Ctrl-C (boatd quits, summary kept)
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    with tempfile.TemporaryDirectory(prefix="floats-boatd-") as tmp:
        if args.config is not None:
            path = args.config
            doc = check_config(path)
            print(f"floats boatd: starting boatd on {doc['boatd']['interface']}:"
                  f"{doc['boatd']['port']} with {path}", file=sys.stderr, flush=True)
        else:
            path = write_config(tmp, host=host, port=port, **world)
            when = ("the first command" if world["start"] == "command" else "now")
            if world["sync_s"] is not None:
                when += f", lock-step every {world['sync_s']:g} s"
            print(f"floats boatd: starting boatd on http://{host}:{port} ({world['course']}, "
                  f"wind {world['wind']}, seed {world['seed']}, {world['model']} boat, speed "
                  f"x{world['speed']:g}, clock from {when})", file=sys.stderr, flush=True)
        try:
            run_boatd(path)
        except (KeyboardInterrupt, SystemExit):
            pass
        except OSError as exc:
            import errno

            if exc.errno != errno.EADDRINUSE:
                raise
            where = (f"{host}:{port}" if args.config is None
                     else f"{doc['boatd']['interface']}:{doc['boatd']['port']}")
            return fail("floats boatd", f"cannot listen on {where}: the port is in use "
                                        "(another boatd?)", EXIT_RUNTIME)
        from floats.protocol.boatd_driver import current_driver

        drv = current_driver()
        if drv is not None:
            summary = drv.stop()
            if summary is not None:
                print(json.dumps(summary), flush=True)
            if drv.sim.error:
                print(f"floats boatd: the simulation failed: {drv.sim.error}", file=sys.stderr)
                return EXIT_RUNTIME
    return 0


def register(sub) -> None:
    p = sub.add_parser("boatd", help="run the boatd daemon with floats' simulated boat as its "
                                     "driver",
                       description="Start boatd (PyPI boatd 3.2.0, floats[boatd]) with floats' "
                                   "driver: its HTTP API on --host:--port serves a simulated "
                                   "boat in the study's wind, for any boatd behaviour "
                                   "(floats control --boatd among them). Works around boatd's "
                                   "PyYAML 6 incompatibility (docs/boatd.md). Stops on "
                                   "SIGTERM, Ctrl-C or POST / {\"quit\": true}, printing the "
                                   "run's summary as one JSON line.")
    p.add_argument("--host", default=None, help="address boatd binds (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="boatd's HTTP port (default 2222)")
    p.add_argument("--course", default=None, type=_course,
                   help="study course name (single-0 ... double-100) or a course TOML file "
                        "(default single-25)")
    p.add_argument("--wind", default=None, help="wind configuration A..I (default A)")
    p.add_argument("--seed", type=int, default=None, help="wind seed (default 0)")
    p.add_argument("--model", choices=("tracksail", "dynamic"), default=None,
                   help="boat model (default tracksail)")
    p.add_argument("--time-limit", type=_number(0.0, MAX_TIME_LIMIT_S, low_open=True),
                   default=None, help="seconds of simulated time before a DNF (default 600)")
    p.add_argument("--speed", type=_number(0.0, 1000.0, low_open=True), default=None,
                   help="times faster than real time (default 1)")
    p.add_argument("--start", choices=("command", "now"), default=None,
                   help="start the clock at the first rudder/sail command or POST "
                        "/floats_start (command, default), or at once (now)")
    p.add_argument("--sync", type=_number(0.0, MAX_TIME_LIMIT_S), default=None, metavar="S",
                   help="lock-step: the boat holds every S simulated seconds until the "
                        "behaviour has read and steered (POST /floats_step; at most 2 wall "
                        "seconds), so a fast --speed loses nothing to boatd's polling "
                        "(default 0: off)")
    p.add_argument("--log", metavar="CSV", default=None,
                   help="trace of the run, one row per simulated second (as floats serve)")
    p.add_argument("--config", metavar="YAML", default=None,
                   help="run boatd on this config instead (any driver, e.g. a real boat's), "
                        "with the same PyYAML fix and checks")
    p.add_argument("--write-config", metavar="DIR", default=None,
                   help="only write boatd-config.yaml and waypoints.txt for floats' driver "
                        "into DIR, print the config's path, and exit")
    p.add_argument("--verbose", action="store_true",
                   help="boatd's debug log (a line per request) on stderr")
    p.set_defaults(func=_cmd_boatd)

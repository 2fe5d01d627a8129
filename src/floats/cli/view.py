"""``floats view``: replay a stored run (a trace CSV or a run of an experiment store) in the
browser, with play/pause, speed and a time slider; ``--compare`` a second run on the same chart."""

from __future__ import annotations

import sys

from floats.errors import FloatsError


def _entries(args):
    from pathlib import Path

    from floats.view import replay as rp

    run = Path(args.run)
    if run.is_dir():
        from floats.experiment.store import has_store, read_runs, read_spec

        if not has_store(run):
            raise FloatsError(f"RUN: {args.run!r} is a directory but not an experiment store")
        if args.time_limit is not None:
            raise FloatsError("--time-limit: only for a trace CSV (a store knows its runs' ends)")
        spec = read_spec(run)
        runs = read_runs(run)
        sel = {"course": args.course, "wind": args.wind, "replicate": args.replicate,
               "controller": args.controller, "fou": args.fou}
        if args.key is None and all(v is None for v in sel.values()):
            raise FloatsError("--key: name the run to replay: --key K, or --course, --wind, "
                              "--replicate, --controller (t1, it2 or a label like it2-fou20), "
                              "--fou")
        i = rp.select_key(runs, key=args.key, **({} if args.key else sel),
                          what="--key" if args.key else "selection")
        entries = [rp.store_entry(run, runs, spec, i)]
        if args.compare is not None:
            c = args.compare
            if c in set(runs["key"]):
                j = rp.select_key(runs, key=c, what="--compare")
            else:
                j = rp.select_key(runs, course=str(runs["course"][i]), wind=str(runs["wind"][i]),
                                  replicate=int(runs["replicate"][i]), controller=c,
                                  what="--compare")
            entries.append(rp.store_entry(run, runs, spec, j))
        title = f"{spec.get('name') or run.name}: {str(runs['course'][i])}, wind " \
                f"{str(runs['wind'][i])}, replicate {int(runs['replicate'][i])}"
        return rp.replay(entries, title)
    if not run.exists():
        raise FloatsError(f"RUN: no such file or store: {args.run!r}")
    for opt in ("key", "wind", "replicate", "controller", "fou"):
        if getattr(args, opt) is not None:
            raise FloatsError(f"--{opt}: selects a run of an experiment store; {args.run!r} is "
                              "a trace file")
    if args.course is None:
        raise FloatsError("--course: a trace CSV does not name its course; give the course it "
                          "sailed (e.g. --course single-25 or a course TOML file)")
    from floats.sim import get_course

    course = get_course(args.course)
    limit = 600.0 if args.time_limit is None else args.time_limit
    entries = [(rp.replay_from_csv(run, course, time_limit_s=limit), course)]
    if args.compare is not None:
        other = Path(args.compare)
        if not other.is_file():
            raise FloatsError(f"--compare: no such trace file: {args.compare!r}")
        entries.append((rp.replay_from_csv(other, course, time_limit_s=limit), course))
    return rp.replay(entries, f"{run.name}: {course.name}")


def _cmd_view(args) -> int:
    data = _entries(args)
    from floats.view import ViewServer, page_html

    if args.html:
        from pathlib import Path

        try:
            Path(args.html).write_text(page_html(embedded=data), encoding="utf-8")
        except OSError as exc:
            raise FloatsError(f"--html: cannot write {args.html}: {exc.strerror or exc}") from None
        print(f"page: {args.html}")
        return 0
    import signal
    import threading

    def _terminate(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    with ViewServer(replay=data, port=args.port, port_option="--port") as view:
        names = ", ".join(b["name"] for b in data["boats"])
        print(f"floats view: serving {view.url} ({names}); Ctrl-C to stop", file=sys.stderr,
              flush=True)
        try:
            threading.Event().wait(args.duration)
        except KeyboardInterrupt:
            pass
    return 0


def register(sub) -> None:
    p = sub.add_parser("view", help="replay a stored run in the browser",
                       description="Replay a run in the browser (docs/view.md): a `floats sail "
                                   "--trace` CSV (give its --course), or one run of an "
                                   "experiment store chosen by --key or by --course, --wind, "
                                   "--replicate, --controller, --fou. Serves the page on "
                                   "127.0.0.1 until Ctrl-C, or writes it as one file (--html).")
    p.add_argument("run", metavar="RUN", help="a trace CSV or an experiment directory")
    p.add_argument("--key", help="the stored run's key")
    p.add_argument("--course", help="the course (a CSV: the course it sailed; a store: select)")
    p.add_argument("--wind", help="select the stored run by wind configuration")
    p.add_argument("--replicate", type=int, help="select the stored run by replicate")
    p.add_argument("--controller", help="select by controller: t1, it2, pid or a label "
                                        "(it2-fou20)")
    p.add_argument("--fou", type=float, help="select by FOU size")
    p.add_argument("--compare", metavar="RUN2",
                   help="a second run on the same chart: another trace CSV, or in a store a key "
                        "or a controller label (same course, wind and replicate)")
    p.add_argument("--time-limit", type=float, default=None,
                   help="a CSV's time limit, to tell a DNF from an early end (default 600)")
    p.add_argument("--port", type=int, default=8765,
                   help="port on 127.0.0.1 (default 8765; 0 = any)")
    p.add_argument("--html", metavar="FILE",
                   help="write a standalone page (data inside, no server needed) and exit")
    p.add_argument("--duration", type=float, default=None, help=argparse_suppress())
    p.set_defaults(func=_cmd_view)


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS

"""A per-process timeline of the first report of a store (`floats report DIR`, no report cache):
when the figure workers are started (forked from the report's process, or asked of the
forkserver), when their warm-up starts and ends, when the main process submits its figure
tasks, when each worker draws (and its CPU seconds), and when the command ends; seconds from
the command's start.

    .venv/bin/python benchmarks/report_timeline.py --store runs/paper --repeat 4

Each round runs the report in a new process, as the CLI does, with hooks that only record
times: in the main process ``floats.analysis._forked.start`` and
``floats._forkserver.start_forkserver`` (whichever starts the workers), ``FigurePool.submit``,
``figures.warm_process`` (the warm-up, in the first forked worker or the forkserver) and every
figure task in the workers (``figures._run_task``); for the forkserver, two modules put before
and after its preload (``floats.analysis.figures._PRELOAD``). Nothing else changes: the same
tasks, the same files. Printed per round: those times, each worker's number of figures, first
start, last end and busy time, the CPU seconds of the main process and of the warming process
at their marks, and the wall time.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_LOG = "FLOATS_TIMELINE_LOG"

_HOOKS = r'''
import os, time
import floats.analysis.figures as figures
def _log(what):
    with open(os.environ["FLOATS_TIMELINE_LOG"], "a") as f:
        f.write(f"{os.getpid()} {time.time():.4f} {time.process_time():.3f} {what}\n")
if not getattr(figures, "_timeline_hooked", False):
    figures._timeline_hooked = True
    _run = figures._run_task
    def _timed(task):
        _log("task-start " + task.name)
        try:
            return _run(task)
        finally:
            _log("task-end " + task.name)
    _timed.__module__, _timed.__qualname__ = figures.__name__, "_run_task"  # pickled by name
    figures._run_task = _timed
    _warm = figures.warm_process
    def _warmed():
        _log("warm-start")
        try:
            return _warm()
        finally:
            _log("warm-end")
    figures.warm_process = _warmed
'''

_PRE = "import _timeline_hooks  # noqa: F401\n"

_POST = r'''
import os, time
with open(os.environ["FLOATS_TIMELINE_LOG"], "a") as f:
    f.write(f"{os.getpid()} {time.time():.4f} {time.process_time():.3f} preload-end\n")
'''

_MAIN = r'''
import os, sys, time
def _log(what):
    with open(os.environ["FLOATS_TIMELINE_LOG"], "a") as f:
        f.write(f"main {time.time():.4f} {time.process_time():.3f} {what}\n")
if __name__ == "__main__":
    import floats._forkserver as fs
    fs.one_blas_thread()  # as the floats command does, before numpy is imported
    from floats.analysis import _forked, figures
    import _timeline_hooks  # noqa: F401 - the forked workers inherit them
    start = fs.start_forkserver
    def _start():
        _log("workers-asked")
        return start()
    fs.start_forkserver = _start
    fork = _forked.start
    def _fork(*a, **k):
        _log("workers-asked")
        return fork(*a, **k)
    _forked.start = _fork
    figures._PRELOAD[:] = ["_timeline_pre", *figures._PRELOAD, "_timeline_post"]
    submit = figures.FigurePool.submit
    def _submit(self, task):
        _log("submit " + task.name)
        return submit(self, task)
    figures.FigurePool.submit = _submit
    from floats.cli import main
    try:
        main(["report", sys.argv[1], "--quiet"])
    except SystemExit as exc:
        if exc.code:
            raise
'''


def _round(store: Path, hooks: Path) -> dict:
    with tempfile.NamedTemporaryFile("r", suffix=".log", delete=False) as f:
        log = Path(f.name)
    env = dict(os.environ, FLOATS_REPORT_CACHE="0", **{_LOG: str(log)})
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(hooks), env.get("PYTHONPATH")) if p)
    t0 = time.time()
    subprocess.run([sys.executable, "-c", _MAIN, str(store)], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    wall = time.time() - t0
    rows = [ln.split(" ", 3) for ln in log.read_text().splitlines()]
    log.unlink()
    out: dict = {"wall": wall, "workers": {}}
    open_tasks: dict = {}
    for pid, t, cpu, what in rows:
        t = float(t) - t0
        if pid == "main":
            if what == "workers-asked":
                out.setdefault("asked", (t, float(cpu)))
            elif what.startswith("submit "):
                out.setdefault("first_submit", (t, float(cpu)))
                out["last_submit"] = (t, float(cpu))
        elif what == "warm-start":
            out["warm_start"] = (t, float(cpu))
        elif what in ("warm-end", "preload-end"):  # (the forkserver: its preload's end)
            out["warm_end"] = (t, float(cpu))
        elif what.startswith("task-start "):
            open_tasks[pid] = t
        elif what.startswith("task-end "):
            w = out["workers"].setdefault(pid, {"n": 0, "first": open_tasks[pid], "busy": 0.0})
            w["n"] += 1
            w["last"] = t
            w["cpu"] = float(cpu)  # a forked child's CPU time starts at 0
            w["busy"] += t - open_tasks.pop(pid)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, type=Path, help="experiment directory")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    if not (args.store / "floats.sqlite").is_file():
        print(f"report_timeline: error: --store: no experiment in {args.store}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="floats-timeline-") as hooks:
        (Path(hooks) / "_timeline_hooks.py").write_text(_HOOKS)
        (Path(hooks) / "_timeline_pre.py").write_text(_PRE)
        (Path(hooks) / "_timeline_post.py").write_text(_POST)
        print(f"store {args.store}; load average {os.getloadavg()[0]:.2f}; seconds from the "
              "command's start (CPU seconds of that process there)")
        for i in range(args.repeat):
            r = _round(args.store.resolve(), Path(hooks))

            def at(key, r=r):
                t, cpu = r.get(key, (float("nan"), float("nan")))
                return f"{t:.2f} ({cpu:.2f})"
            print(f"round {i + 1}: workers asked {at('asked')}, warm-up starts "
                  f"{at('warm_start')}, ends {at('warm_end')}, tasks submitted "
                  f"{at('first_submit')} to "
                  f"{at('last_submit')}, wall {r['wall']:.2f}")
            for pid, w in sorted(r["workers"].items()):
                span = w["last"] - w["first"]
                print(f"  worker {pid}: {w['n']} figures, {w['first']:.2f} -> {w['last']:.2f}, "
                      f"busy {w['busy']:.2f} s ({100 * w['busy'] / max(span, 1e-9):.0f} %), "
                      f"CPU {w['cpu']:.2f} s")
        print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

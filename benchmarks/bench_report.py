"""The report's wall time (`floats report DIR`, warm), this code against an older commit, and
where the time goes (cProfile's top lines).

    .venv/bin/python benchmarks/bench_report.py --store runs/paper            # needs a store
    .venv/bin/python benchmarks/bench_report.py --store runs/paper --old 84cf2ca --repeat 5
    .venv/bin/python benchmarks/bench_report.py --store runs/paper --make     # sail it first

Each repeat is one whole `python -m floats.cli report DIR` process (imports, statistics,
tables, figures, page), timed from outside; the best of ``--repeat`` is the figure (the
machine may be shared). ``--old REF`` extracts ``REF``'s ``src/`` with ``git archive`` into a
temporary directory and times it the same way, one after the other (PYTHONPATH points there),
so old and new are measured in the same session, their repeats interleaved (old, new, new,
old, ...: a change of the machine's load hits both); the CPU time of the whole process tree is
printed too (on Linux the benchmark adopts orphaned descendants, so that the figure pool's
forkserver and its workers are counted), and apart from it the CPU time of the report's main
process alone (read, statistics, tables, pages: what the figure workers run beside).
``--profile`` runs the report under cProfile (for both
codes) twice and prints the top lines by cumulative time: the main process as it runs (the
figures are drawn in worker processes), then everything in one process
(``FLOATS_REPORT_WORKERS=1``), which shows where the figure workers' time goes.
The floor: the first report of a store takes at most half the time of sailing its grid
(``floats run --preset paper``, warm); ``--grid`` times that run too, into a temporary
directory, once in every round of the repeats, and checks the best report against 0.5 x the
best grid (``--floor S``: a
fixed number of seconds instead), for the default report (every figure as PNG); ``--svg``
also times ``floats report --svg`` (every figure as SVG too, as every report before 0.2
wrote: old against ``new --svg`` is the like-for-like comparison). New and old code run
with ``FLOATS_REPORT_CACHE=0`` (the whole report is written: old code with a report cache
would read one back); ``--phases`` also times the main process's work without figures phase
by phase (its imports, reading the store, ``scipy.special``'s import, the analyses, the tables;
CPU seconds, old and new interleaved, medians); ``--cache`` also times a report of an
unchanged store (a copy of ``--store`` whose report and cache were written once:
``floats.analysis.cache`` reads it back); ``--first`` also times the first report as the
``floats`` command writes it, the cache on (the store's key computed, each figure's key,
the report saved for next time) on a copy of ``--store`` with no report.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _env(src: Path | None, extra: dict | None = None) -> dict:
    env = dict(os.environ, **(extra or {}))
    if src is not None:
        env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _subreaper() -> None:
    """Linux: become the reaper of orphaned descendants (the figure pool's forkserver outlives
    the report's main process by a moment and is not its child's to wait for), so that their
    CPU time is counted too (:func:`_reap`)."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except Exception:  # noqa: BLE001 - CPU then misses the forkserver's processes
        pass


def _reap() -> None:
    while True:
        try:
            os.waitpid(-1, 0)
        except ChildProcessError:
            return


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)  # every waited-for descendant
    return r.ru_utime + r.ru_stime


# `floats report` as `python -m floats.cli` runs it, then the CPU seconds of that process alone
# (RUSAGE_SELF: not its figure workers, which it may have forked and waited for itself)
_REPORT = """
import os, resource, sys
try:
    from floats.cli import console_main as entry
except ImportError:  # (older code: its console script called main)
    from floats.cli import main as entry
try:
    code = entry(sys.argv[1:])
finally:
    r = resource.getrusage(resource.RUSAGE_SELF)
    with open(os.environ["FLOATS_BENCH_SELF_CPU"], "w") as f:
        f.write(repr(r.ru_utime + r.ru_stime))
sys.exit(code)
"""


def _time_report(store: Path, src: Path | None, repeat: int,
                 cpus: list | None = None, extra: tuple = (), env: dict | None = None,
                 mains: list | None = None) -> list[float]:
    import tempfile

    walls = []
    for _ in range(repeat):
        with tempfile.NamedTemporaryFile("r", suffix=".cpu") as own:
            c0 = _cpu()
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", _REPORT, "report", str(store), *extra],
                           check=True, stdout=subprocess.DEVNULL,
                           env={**_env(src, env), "FLOATS_BENCH_SELF_CPU": own.name})
            walls.append(time.perf_counter() - t0)
            if mains is not None:  # the report's own process
                mains.append(float(own.read()))
        _reap()  # the forkserver and its workers, reparented here
        if cpus is not None:
            cpus.append(_cpu() - c0)
    return walls


def _profile(store: Path, src: Path | None, top: int, label: str, one_process: bool) -> None:
    """cProfile's top lines of one report: the main process as it runs (figures in worker
    processes), or with ``one_process`` everything drawn in the main process
    (``FLOATS_REPORT_WORKERS=1``), which shows where the figure workers' time goes."""
    env = _env(src, {"FLOATS_REPORT_CACHE": "0"})  # the whole report, not the cache's
    if one_process:
        env["FLOATS_REPORT_WORKERS"] = "1"
    with tempfile.TemporaryDirectory(prefix="floats-prof-") as tmp:
        out = Path(tmp) / "prof.out"
        subprocess.run([sys.executable, "-m", "cProfile", "-o", str(out), "-m", "floats.cli",
                        "report", str(store)], check=True, env=env, stdout=subprocess.DEVNULL)
        _reap()
        import io
        import pstats

        buf = io.StringIO()
        pstats.Stats(str(out), stream=buf).sort_stats("cumulative").print_stats(top)
        lines = [ln for ln in buf.getvalue().splitlines() if ln.strip()]
        where = ("everything in one process, FLOATS_REPORT_WORKERS=1" if one_process
                 else "main process; figures in worker processes")
        print(f"--- cProfile of {label} (top {top} by cumulative time, {where}) ---")
        print("\n".join(lines[-(top + 2):]))


PHASES = ("imports", "read", "scipy.special", "analyse", "tables", "tables html")


def _phases(store: Path) -> None:
    """(In a child process, with old or new code on PYTHONPATH.) The report's main-process
    work without figures, one phase after another, and print the CPU seconds of each as JSON:
    the imports, reading the store (old code: ``read_runs`` and the ``status`` it did next),
    ``scipy.special``'s import, the analysis of every variant, the tables written, their
    HTML."""
    import json

    c = time.process_time
    times, t = {}, c()
    import numpy

    from floats.analysis import variants
    from floats.analysis.cells import AnalysisConfig, analyse
    from floats.analysis.page import wind_table
    from floats.analysis.tables import study_tables, write_tables
    from floats.experiment import store as st
    times["imports"], t = c() - t, c()
    spec = st.read_spec(store)
    if hasattr(st, "_read_runs"):
        runs = st._read_runs(store)[0]
    else:  # the old code read the runs, then counted the missing ones with status()
        runs = st.read_runs(store)
        st.status(store)
    times["read"], t = c() - t, c()
    from floats.analysis import stats  # the analysis' normal CDF, as the analysis loads it
    stats._ndtr(numpy.zeros(1))  # (old code: import scipy.special)
    times["scipy.special"], t = c() - t, c()
    defs = dict(spec.get("course_defs") or {})
    found = [analyse(variants.runs_of_variant(runs, v), AnalysisConfig(), course_defs=defs)
             for v in variants.variants_of(runs)]
    times["analyse"], t = c() - t, c()
    with tempfile.TemporaryDirectory() as tmp:
        tables = [t_ for a in found for t_ in (*study_tables(a), wind_table(spec, a.winds))]
        write_tables(tables, tmp)
        times["tables"], t = c() - t, c()
        "".join(t_.to_html() for t_ in tables)
        times["tables html"] = c() - t
    print(json.dumps(times))


def _time_phases(store: Path, codes: list[tuple], repeat: int) -> None:
    """The main process's phases (:func:`_phases`), old and new interleaved, medians."""
    import json

    got: dict[str, list[dict]] = {label: [] for label, *_ in codes}
    for _label, src, *_ in codes:  # once each, not counted: the old code's bytecode compiled
        subprocess.run([sys.executable, __file__, "--store", str(store), "--_phases"],
                       check=True, env=_env(src), capture_output=True)
    for i in range(repeat):
        for label, src, *_ in (codes if i % 2 == 0 else codes[::-1]):
            out = subprocess.run([sys.executable, __file__, "--store", str(store), "--_phases"],
                                 check=True, env=_env(src), capture_output=True, text=True)
            got[label].append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"--- the main process's work without figures, CPU s, median of {repeat} "
          f"(load average now {os.getloadavg()[0]:.2f}) ---")
    print(f"{'':>22}  " + "  ".join(f"{p:>13}" for p in (*PHASES, "total")))
    med = {}
    for label, runs in got.items():
        med[label] = {p: statistics.median(r[p] for r in runs) for p in PHASES}
        med[label]["total"] = statistics.median(sum(r.values()) for r in runs)
        print(f"{label:>22}: " + "  ".join(f"{med[label][p]:13.3f}" for p in
                                           (*PHASES, "total")))
    if len(codes) > 1:
        a, b = med[codes[0][0]], med[codes[-1][0]]
        print(f"{'new / old':>22}: " + "  ".join(
            f"{b[p] / a[p]:13.2f}" if a[p] else f"{'':>13}" for p in (*PHASES, "total")))


def _time_grid(out: Path) -> float:
    """Wall time of ``floats run --preset paper`` (this tree) into a new directory ``out``."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "floats.cli", "run", "--preset", "paper", "--out",
                    str(out), "--quiet"], check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    _reap()
    shutil.rmtree(out, ignore_errors=True)
    return wall


def _extract(ref: str, dest: Path) -> Path:
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "src"], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest / "src"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, type=Path, help="experiment directory")
    ap.add_argument("--make", action="store_true",
                    help="sail the paper preset into --store first (if it has no runs)")
    ap.add_argument("--old", metavar="REF", help="also time this git commit's code")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--floor", type=float, default=None,
                    help="seconds (default: half the --grid time; without --grid, no check)")
    ap.add_argument("--grid", action="store_true",
                    help="also time `floats run --preset paper` (warm, into a temporary "
                         "directory): the floor is half of it")
    ap.add_argument("--svg", action="store_true",
                    help="also time this tree's `floats report --svg` (SVGs too)")
    ap.add_argument("--first", action="store_true",
                    help="also time the first report as the floats command writes it: the "
                         "report cache on (its keys computed, the report saved), on a copy "
                         "of --store whose report is removed before each round")
    ap.add_argument("--cache", action="store_true",
                    help="also time this tree's report of an unchanged store (the report cache "
                         "current; on a copy of the store)")
    ap.add_argument("--phases", action="store_true",
                    help="also time the main process's phases without figures (read, "
                         "analysis, tables), old and new interleaved, --repeat times each")
    ap.add_argument("--_phases", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._phases:
        _phases(args.store)
        return 0
    _subreaper()
    if args.make and not (args.store / "floats.sqlite").is_file():
        subprocess.run([sys.executable, "-m", "floats.cli", "run", "--preset", "paper",
                        "--out", str(args.store), "--quiet"], check=True)
    from floats.experiment import store

    n = int(store.read_runs(args.store)["key"].size)
    print(f"store {args.store}: {n} runs; load average {os.getloadavg()[0]:.2f}; "
          f"best of {args.repeat}")
    tmp = Path(tempfile.mkdtemp(prefix="floats-old-"))
    try:
        # (label, code, arguments, environment, store); "new" writes the whole report (its
        # cache off: like for like with old code); "new, unchanged store" reads it back
        off = {"FLOATS_REPORT_CACHE": "0"}
        codes: list[tuple] = [("new (this tree)", None, (), off, args.store)]
        if args.svg:
            codes.append(("new --svg", None, ("--svg",), off, args.store))
        if args.old:
            codes.insert(0, (f"old ({args.old})", _extract(args.old, tmp), (), off, args.store))
        if args.cache:
            copy = tmp / "unchanged"
            copy.mkdir()
            shutil.copy2(args.store / "floats.sqlite", copy / "floats.sqlite")
            _time_report(copy, None, 1)  # its report and cache, written once
            codes.append(("new, unchanged store", None, (), {}, copy))
        if args.first:
            first = tmp / "first"
            first.mkdir()
            shutil.copy2(args.store / "floats.sqlite", first / "floats.sqlite")
            codes.append(("new, first (cache on)", None, (), {}, first))
        _time_report(args.store, None, 1, env=off)  # warm the disk cache and numba's
        if args.phases:
            _time_phases(args.store, [c for c in codes if c[0].startswith(("old", "new ("))],
                         args.repeat)
        walls: dict[str, list[float]] = {label: [] for label, *_ in codes}
        cpus: dict[str, list[float]] = {label: [] for label, *_ in codes}
        mains: dict[str, list[float]] = {label: [] for label, *_ in codes}
        grids: list[float] = []
        for i in range(args.repeat):  # interleaved: a change of the machine's load hits both
            for label, src, extra, env, where in (codes if i % 2 == 0 else codes[::-1]):
                if label.startswith("new, first"):  # no saved report: all of it written
                    shutil.rmtree(where / "report", ignore_errors=True)
                walls[label] += _time_report(where, src, 1, cpus[label], extra, env,
                                             mains[label])
            if args.grid:  # the grid too, in every round
                grids.append(_time_grid(tmp / "grid"))
        best = {}
        for label, *_ in codes:
            w, c = walls[label], cpus[label]
            best[label] = min(w)
            print(f"{label:>22}: best {min(w):.2f} s wall, median {statistics.median(w):.2f} "
                  f"(all: {', '.join(f'{x:.2f}' for x in w)}); CPU (all processes) best "
                  f"{min(c):.2f} s, median {statistics.median(c):.2f}; the main process's "
                  f"CPU best {min(mains[label]):.2f} s, median "
                  f"{statistics.median(mains[label]):.2f}", flush=True)
        print(f"load average now {os.getloadavg()[0]:.2f}")
        if args.old:
            a = best[codes[0][0]]
            for label, *_ in codes[1:]:
                b = best[label]
                print(f"speed-up, {label}: {a / b:.2f}x ({a:.2f} s -> {b:.2f} s)")
                ma, mb = (statistics.median(mains[k]) for k in (codes[0][0], label))
                print(f"main process CPU, {label}: {ma / mb:.2f}x less (median {ma:.2f} s -> "
                      f"{mb:.2f} s)")
        new = best["new (this tree)"]
        floor = args.floor
        if args.grid:
            grid = min(grids)
            print(f"floats run --preset paper: best {grid:.2f} s wall, median "
                  f"{statistics.median(grids):.2f} (all: {', '.join(f'{x:.2f}' for x in grids)}"
                  "); best report / best grid: old "
                  + (f"{best[codes[0][0]] / grid:.2f}, " if args.old else "")
                  + f"new {new / grid:.2f}"
                  + (f", first with the cache on {best['new, first (cache on)'] / grid:.2f}"
                     if args.first else "")
                  + f"; load average now {os.getloadavg()[0]:.2f}")
            floor = 0.5 * grid if floor is None else floor
        if floor is not None:
            print(f"floor {floor:.2f} s: {'PASS' if new <= floor else 'FAIL'}")
        if args.profile:
            for one in (False, True):
                for label, src, *_ in codes:
                    if label.startswith(("old", "new (")):
                        _profile(args.store, src, args.top, label, one)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0 if floor is None or best["new (this tree)"] <= floor else 1


if __name__ == "__main__":
    sys.exit(main())

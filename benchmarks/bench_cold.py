"""A newcomer's first `floats reproduce`: from the command's start to the first finished run
(compilation included), to the last run, and to the report; cold (nothing compiled) and warm.

    .venv/bin/python benchmarks/bench_cold.py                    # paper preset, emptied cache
    .venv/bin/python benchmarks/bench_cold.py --preset smoke --repeat 2
    .venv/bin/python benchmarks/bench_cold.py --fresh-venv       # a new virtual env as well

Cold means an empty numba cache: the command runs with ``NUMBA_CACHE_DIR`` pointing at a new
empty directory, so every kernel compiles, exactly as on a fresh install (``--fresh-venv``
also builds a new virtual environment and pip-installs this tree into it, which takes a few
minutes and needs the packages in pip's cache or the network; its install time is not
counted). Warm runs the same command again with that cache filled. Each run sails into a new
temporary experiment directory. The first finished run and the last one are seen by polling
the store (read-only, every 50 ms); the report by the command's exit. The stderr lines of the
command are echoed with their times, so "compiling kernels (first run only)…" shows when it
is said. After the warm run the same command runs again on its directory (every run stored:
it must say so within a second and, the report being current, finish within 3 s), and once
more with the report removed (written again from the stored runs). Floors: compilation
(start to first finished run) <= 10 s cold.

``--sail`` measures a first ``floats sail --controller it2 --fou 20 --json`` instead: cold
(a new empty cache each repeat) and warm (the same cache again), the same command for every
``--against SRC`` tree too (another checkout's ``src``, put first on ``PYTHONPATH``: old and
new side by side, interleaved, in one sitting). Floor: cold <= 10 s over warm (the best of
the repeats). The time counted is the command's, from start to exit; beside it the CPU
seconds of the command and its helper process, cold over warm (the compilation's work,
which other jobs on a shared machine inflate less than its wall time).

    .venv/bin/python benchmarks/bench_cold.py --sail --repeat 3 --against ../main/src
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _count(db: Path) -> int:
    if not db.is_file():
        return 0
    try:
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True, timeout=0.2)
        try:
            return int(con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
        finally:
            con.close()
    except sqlite3.Error:
        return 0


def run_once(python: str, preset: str, cache_dir: Path, label: str, echo: bool,
             out: Path | None = None, keep: bool = False) -> dict:
    out = Path(tempfile.mkdtemp(prefix="floats-cold-")) if out is None else out
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONUNBUFFERED="1")
    t0 = time.perf_counter()
    proc = subprocess.Popen([python, "-m", "floats.cli", "reproduce", "--preset", preset,
                             "--out", str(out)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    times: dict = {}
    lines: list[str] = []

    def read_err():
        for line in proc.stderr:
            t = time.perf_counter() - t0
            lines.append(f"  {t:6.2f} s | {line.rstrip()}")
            times.setdefault("first_line", t)
            if "compiling kernels" in line:
                times.setdefault("compiling_said", t)

    reader = threading.Thread(target=read_err, daemon=True)
    reader.start()
    db = out / "floats.sqlite"
    total = None
    while proc.poll() is None:
        n = _count(db)
        t = time.perf_counter() - t0
        if n > 0:
            times.setdefault("first_run", t)
        if total is None and n > 0:
            try:
                con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
                total = int(con.execute("SELECT COUNT(*) FROM plan").fetchone()[0])
                con.close()
            except sqlite3.Error:
                total = None
        if total and n >= total:
            times.setdefault("last_run", t)
        time.sleep(0.05)
    stdout = proc.stdout.read()
    times["report"] = time.perf_counter() - t0
    reader.join(timeout=2)
    if proc.returncode != 0:
        print("\n".join(lines), file=sys.stderr)
        raise SystemExit(f"{label}: floats reproduce failed ({proc.returncode})")
    if echo:
        print(f"{label}: stderr of floats reproduce")
        print("\n".join(lines[:8] + (["  ..."] if len(lines) > 9 else [])
                        + (lines[-1:] if len(lines) > 8 else [])))
        print("  stdout | " + stdout.strip().replace("\n", "\n  stdout | "))
    if keep:
        times["out"] = out
    else:
        shutil.rmtree(out, ignore_errors=True)
    return times


SAIL = ["sail", "--controller", "it2", "--fou", "20", "--json"]


def sail_once(python: str, cache_dir: Path, src: str | None) -> tuple[float, str, str, float]:
    """Seconds of one ``floats sail`` with this numba cache, its stdout and stderr, and the
    CPU seconds (user + system) of the command and the helper process it waits for (less
    sensitive than wall time to other jobs on a shared machine)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONUNBUFFERED="1")
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join([src] + [p for p in [env.get("PYTHONPATH")] if p])
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([python, "-m", "floats.cli", *SAIL], env=env, capture_output=True,
                          text=True)
    t = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"floats sail failed ({proc.returncode}): {proc.stderr.strip()}")
    return t, proc.stdout, proc.stderr, cpu


def bench_sail(python: str, repeat: int, against: list[str], floor: float, tmp: Path) -> int:
    trees = [("this tree", None)] + [(src, str(Path(src).resolve())) for src in against]
    print(f"floats {' '.join(SAIL)}; python {python}; cold = empty numba cache, warm = the "
          f"same cache again")
    best: dict[str, tuple[float, float]] = {}
    over: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    outs: dict[str, str] = {}
    for i in range(repeat):
        for label, src in trees:
            cache = Path(tempfile.mkdtemp(prefix="numba-cache-", dir=tmp))
            load = os.getloadavg()[0]
            cold, out, err, cpu_cold = sail_once(python, cache, src)
            warm, out2, _, cpu_warm = sail_once(python, cache, src)
            if out2 != out:
                raise SystemExit(f"{label}: the warm run printed another result than the cold")
            outs.setdefault(label, out)
            said = "'compiling' said" if "compiling kernels" in err else "nothing said"
            print(f"  {label:>12} #{i + 1}: load {load:4.2f}  cold {cold:6.2f} s  warm "
                  f"{warm:5.2f} s  over warm {cold - warm:6.2f} s  ({said}); CPU s cold "
                  f"{cpu_cold:5.2f}, warm {cpu_warm:4.2f}")
            cpu.setdefault(label, []).append(cpu_cold - cpu_warm)
            shutil.rmtree(cache, ignore_errors=True)
            over.setdefault(label, []).append(cold - warm)
            b = best.get(label)
            if b is None or cold - warm < b[0] - b[1]:
                best[label] = (cold, warm)
    if len(set(outs.values())) > 1:
        print("note: the trees sailed different results: " + repr(outs))
    ref = best["this tree"][0] - best["this tree"][1]
    med = statistics.median(over["this tree"])
    for label, (cold, warm) in best.items():
        m = statistics.median(over[label])
        c = statistics.median(cpu[label])
        print(f"  {label:>12}: best cold {cold:6.2f} s, over warm {cold - warm:6.2f} s; median "
              f"over warm {m:6.2f} s, CPU {c:5.2f} s" + (
                  "" if label == "this tree" else
                  f"; this tree / it: best {ref / (cold - warm):.2f}, median {med / m:.2f}, "
                  f"CPU {statistics.median(cpu['this tree']) / c:.2f}"))
    ok = ref <= floor
    print(f"first floats sail: {ref:.2f} s over warm: {'PASS' if ok else 'FAIL'} "
          f"(floor {floor:g} s); load average now {os.getloadavg()[0]:.2f}")
    return 0 if ok else 1


def fresh_venv(dest: Path) -> str:
    subprocess.run([sys.executable, "-m", "venv", str(dest)], check=True)
    py = str(dest / "bin" / "python")
    subprocess.run([py, "-m", "pip", "install", "-q", str(ROOT)], check=True)
    return py


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--repeat", type=int, default=1, help="cold runs (each with a new cache)")
    ap.add_argument("--fresh-venv", action="store_true")
    ap.add_argument("--floor", type=float, default=10.0, help="seconds to the first run, cold")
    ap.add_argument("--sail", action="store_true",
                    help="measure a first `floats sail` (cold over warm) instead")
    ap.add_argument("--against", action="append", default=[], metavar="SRC",
                    help="with --sail: the same measure of another tree's src (repeatable)")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="floats-bench-cold-"))
    try:
        python = fresh_venv(tmp / "venv") if args.fresh_venv else sys.executable
        if args.sail:
            return bench_sail(python, args.repeat, args.against, args.floor, tmp)
        print(f"floats reproduce --preset {args.preset}; python {python}; "
              f"load average {os.getloadavg()[0]:.2f}")
        cold = []
        for i in range(args.repeat):
            cache = tmp / f"numba-cache-{i}"
            cache.mkdir()
            cold.append(run_once(python, args.preset, cache, f"cold {i + 1}", echo=i == 0))
        warm = run_once(python, args.preset, tmp / "numba-cache-0", "warm", echo=False,
                        keep=True)
        # the same command again: every run stored, the report current (then: the report
        # removed, so that it is written again from the stored runs)
        again = run_once(python, args.preset, tmp / "numba-cache-0", "again", echo=True,
                         out=warm["out"], keep=True)
        shutil.rmtree(warm["out"] / "report")
        rewrite = run_once(python, args.preset, tmp / "numba-cache-0", "report again",
                           echo=True, out=warm["out"])

        def row(label, t):
            return (f"{label:>8}: first run finished {t.get('first_run', float('nan')):6.2f} s,"
                    f" last run {t.get('last_run', float('nan')):6.2f} s, report done "
                    f"{t['report']:6.2f} s"
                    + (f" ('compiling' said at {t['compiling_said']:.2f} s)"
                       if "compiling_said" in t else ""))

        for i, t in enumerate(cold):
            print(row(f"cold {i + 1}", t))
        print(row("warm", warm))
        for label, t in (("again, all runs stored, report current", again),
                         ("again, all runs stored, report removed", rewrite)):
            print(f"{label}: first line on stderr at {t.get('first_line', float('nan')):.2f} "
                  f"s, done at {t['report']:.2f} s")
        best = min(t.get("first_run", float("inf")) for t in cold)
        comp = best - warm.get("first_run", 0.0)
        print(f"compilation ~ cold first run - warm first run = {comp:.2f} s; "
              f"cold first run (best) {best:.2f} s: "
              f"{'PASS' if best <= args.floor else 'FAIL'} (floor {args.floor:g} s)")
        return 0 if best <= args.floor else 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

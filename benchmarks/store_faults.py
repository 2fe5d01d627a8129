"""The long fault cases of the experiment store, on a real grid and real `floats run` processes.

    .venv/bin/python benchmarks/store_faults.py                    # the paper grid, all cases
    .venv/bin/python benchmarks/store_faults.py --preset smoke     # a quick pass
    .venv/bin/python benchmarks/store_faults.py --only kill --kills 20

Cases (each prints one line per trial and a summary; exit code 1 when any trial fails):

* ``kill``: SIGKILL of the `floats run` process (the run only, as a crash or the OOM killer
  would) at ``--kills`` moments, half spread over its first 2 s (start-up, store creation,
  planning, warm-up), half over the rest of an uninterrupted run's wall time. Each time: no
  process of the run may be left after 20 s, the same command must then finish (exit 0), and
  the resumed store must equal an uninterrupted run in every metric of every run, every kept
  trace must decode and equal the uninterrupted one, and ``integrity_check`` must pass.
* ``disk``: the store on a tiny tmpfs (needs root for ``mount``): full while the store is
  created, and full in the middle of the run. Each must exit 1 with one line; after the space
  comes back (``mount -o remount,size=``) the same command must finish, equal to the reference.
* ``bytes``: random bytes written over a finished store's database at random places, and
  over the write-ahead log of a killed run. Each trial is "detected" (``floats status`` exits
  1 naming the damage, and ``floats run`` repairs what it can or refuses in one line) or
  "harmless" (nothing detected, and the store still equals the reference in every metric and
  trace); silent damage (nothing detected but a difference) fails the trial.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FLOATS = [sys.executable, "-m", "floats.cli"]
METRICS = ("rmse_deg", "finished", "finish_time_s", "distance_m", "mean_cross_track_m",
           "rudder_effort_deg", "n_steps", "status")


def _run(args: list, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([*FLOATS, *map(str, args)], capture_output=True, text=True, **kw)


def _last(text: str) -> str:
    lines = text.strip().splitlines()
    return lines[-1] if lines else ""


def _compare(ref_dir: Path, d: Path) -> str | None:
    """None when ``d`` holds exactly the runs and traces of ``ref_dir``, else what differs."""
    from floats.errors import FloatsError

    try:
        return _differences(ref_dir, d)
    except (FloatsError, sqlite3.DatabaseError) as exc:
        return f"reading it fails: {' '.join(str(exc).split())[:100]}"


def _differences(ref_dir: Path, d: Path) -> str | None:
    from floats.experiment.store import read_runs, read_trace, store_path

    a, b = read_runs(ref_dir), read_runs(d)
    if list(a["key"]) != list(b["key"]):
        return f"{len(b['key'])} runs stored, {len(a['key'])} expected (or a different order)"
    for m in METRICS:
        if not np.array_equal(a[m], b[m], equal_nan=a[m].dtype.kind == "f"):
            return f"metric {m} differs"
    with sqlite3.connect(f"{store_path(ref_dir).resolve().as_uri()}?mode=ro", uri=True) as con:
        keys = [k for (k,) in con.execute("SELECT key FROM traces ORDER BY key")]
    con.close()
    for k in keys:
        ta, tb = read_trace(ref_dir, k), read_trace(d, k)  # StoreError if it does not decode
        if tb is None or set(ta) != set(tb) or not all(
                np.array_equal(ta[f], tb[f], equal_nan=True) for f in ta):
            return f"trace {k} differs"
    with sqlite3.connect(store_path(d)) as con:
        ok = con.execute("PRAGMA integrity_check").fetchone()[0]
    con.close()
    return None if ok == "ok" else f"integrity_check: {ok}"


def _children(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            continue
        for k in map(int, kids):
            if k not in out:
                out.add(k)
                todo.append(k)
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _reference(args, work: Path) -> tuple[Path, float]:
    ref = work / "ref"
    t0 = time.perf_counter()
    r = _run(["run", "--preset", args.preset, "--out", ref, "--quiet"])
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"reference run failed: {r.stderr}")
    print(f"reference: `floats run --preset {args.preset}` uninterrupted in {wall:.1f} s")
    return ref, wall


# -- SIGKILL at many moments -----------------------------------------------------------------
def case_kill(args, work: Path, ref: Path, wall: float) -> list[bool]:
    n_early = args.kills // 2
    n_late = args.kills - n_early
    moments = [2.0 * (i + 1) / n_early for i in range(n_early)]
    moments += [2.0 + (wall - 2.0) * (i + 0.5) / n_late for i in range(n_late)]
    oks = []
    for i, t in enumerate(moments):
        d = work / f"kill{i}"
        p = subprocess.Popen([*FLOATS, "run", "--preset", args.preset, "--out", str(d),
                              "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        kids: set[int] = set()
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < t and p.poll() is None:
            kids |= _children(p.pid)
            time.sleep(0.01)
        kids |= _children(p.pid)
        finished_first = p.poll() is not None
        p.kill()
        p.wait()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and any(_alive(k) for k in kids):
            time.sleep(0.1)
        left = [k for k in kids if _alive(k)]
        from floats.experiment.store import status

        try:
            before = status(d)["done"]
        except Exception as exc:  # noqa: BLE001 - reported as the state found
            before = f"({type(exc).__name__})"
        t1 = time.perf_counter()
        r = _run(["run", "--preset", args.preset, "--out", d, "--quiet"])
        resume_s = time.perf_counter() - t1
        diff = _compare(ref, d) if r.returncode == 0 else f"resume exit {r.returncode}"
        ok = r.returncode == 0 and diff is None and not left
        oks.append(ok)
        notes = [ln for ln in r.stderr.splitlines() if "note:" in ln]
        print(f"  kill {i + 1:2d} at {t:5.2f} s: {before} runs stored"
              f"{' (had finished)' if finished_first else ''}, {len(kids)} child processes, "
              f"{len(left)} left after 20 s; resumed in {resume_s:.1f} s (exit {r.returncode})"
              f"{'; ' + notes[0].split('note: ')[1][:70] if notes else ''}: "
              f"{'equal to the uninterrupted run' if diff is None else 'DIFFERS: ' + diff}")
        shutil.rmtree(d, ignore_errors=True)
    print(f"kill: {sum(oks)}/{len(oks)} resumed to a store equal to the uninterrupted run, "
          "no process left behind")
    return oks


# -- a full disk ----------------------------------------------------------------------------
def _mount(*a) -> bool:
    return subprocess.run(["mount", *a], capture_output=True).returncode == 0


def case_disk(args, work: Path, ref: Path, wall: float) -> list[bool]:
    from floats.experiment.store import store_path

    if os.geteuid() != 0:
        print("disk: skipped (needs root to mount a tmpfs)")
        return []
    final = store_path(ref).stat().st_size
    oks = []
    for label, size in (("during creation", 16 * 1024), ("mid-run", final // 2)):
        disk = work / f"disk-{label.split()[0]}"
        disk.mkdir()
        if not _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(disk)):
            print("disk: skipped (cannot mount a tmpfs)")
            return oks
        try:
            d = disk / "exp"
            r = _run(["run", "--preset", args.preset, "--out", d, "--quiet"])
            line = _last(r.stderr)
            one_line = len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
            _mount("-o", f"remount,size={final * 4 + 2**20}", str(disk))
            r2 = _run(["run", "--preset", args.preset, "--out", d, "--quiet"])
            diff = _compare(ref, d) if r2.returncode == 0 else f"resume exit {r2.returncode}"
            ok = r.returncode == 1 and one_line and r2.returncode == 0 and diff is None
            oks.append(ok)
            print(f"  tmpfs of {size // 1024} KiB, full {label}: exit {r.returncode}, "
                  f"{line!r}; space back: exit {r2.returncode}, "
                  f"{'equal to the uninterrupted run' if diff is None else 'DIFFERS: ' + diff}")
        finally:
            subprocess.run(["umount", "-l", str(disk)], capture_output=True)
    print(f"disk: {sum(oks)}/{len(oks)} one line (exit 1), then resumed to the reference")
    return oks


# -- random bytes ---------------------------------------------------------------------------
def _status(d: Path) -> tuple[int, str]:
    r = _run(["status", d])
    return r.returncode, _last(r.stderr)


def case_bytes(args, work: Path, ref: Path, wall: float) -> list[bool]:
    from floats.experiment.store import store_path

    rng = random.Random(args.seed)
    oks = []
    counts = {"detected": 0, "harmless": 0, "silent": 0}
    for i in range(args.byte_trials):
        d = work / f"bytes{i}"
        shutil.copytree(ref, d)
        path = store_path(d)
        size = path.stat().st_size
        where = rng.randrange(4096, size - 64)  # page 1 (the header) left alone
        n = rng.choice([8, 64, 512, 4096])
        with open(path, "r+b") as fh:
            fh.seek(where)
            fh.write(rng.randbytes(n))
        rc, line = _status(d)
        if rc == 1:
            r = _run(["run", "--preset", args.preset, "--out", d, "--quiet"])
            healed = r.returncode == 0 and _compare(ref, d) is None
            what = ("repaired by the next run" if healed
                    else f"run: exit {r.returncode}, {_last(r.stderr)[:90]!r}")
            ok = healed or (r.returncode == 1 and "damaged" in r.stderr
                            and len(r.stderr.strip().splitlines()) == 1)
            kind = "detected"
        else:
            diff = _compare(ref, d)
            ok, kind = diff is None, "harmless" if diff is None else "silent"
            what = "store equals the reference" if ok else f"SILENT DAMAGE: {diff}"
        counts[kind] += 1
        oks.append(ok)
        print(f"  db: {n:4d} random bytes at {where:8d}: status exit {rc} "
              f"{line[:100]!r}; {what}")
        shutil.rmtree(d, ignore_errors=True)
    # the WAL of a killed run
    for i in range(args.wal_trials):
        d = work / f"wal{i}"
        p = subprocess.Popen([*FLOATS, "run", "--preset", args.preset, "--out", str(d),
                              "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(2.0 + (wall - 2.0) * (0.3 + 0.4 * rng.random()))
        p.kill()
        p.wait()
        wal = d / "floats.sqlite-wal"
        if not wal.exists() or wal.stat().st_size < 4096:
            print(f"  wal: trial {i}: no write-ahead log left by the kill; skipped")
            shutil.rmtree(d, ignore_errors=True)
            continue
        size = wal.stat().st_size
        where = rng.randrange(32, size - 64)
        n = rng.choice([8, 64, 512])
        with open(wal, "r+b") as fh:
            fh.seek(where)
            fh.write(rng.randbytes(n))
        rc, line = _status(d)
        r = _run(["run", "--preset", args.preset, "--out", d, "--quiet"])
        notes = [ln.split("note: ")[1] for ln in r.stderr.splitlines() if "note: " in ln]
        diff = _compare(ref, d) if r.returncode == 0 else f"run exit {r.returncode}"
        ok = diff is None
        kind = "detected" if (rc == 1 or notes) else "harmless"
        if not ok and kind == "harmless":
            kind = "silent"
        counts[kind] += 1
        oks.append(ok)
        print(f"  wal: {n:3d} random bytes at {where:8d} of {size}: status exit {rc} "
              f"{line[:90]!r}; run: {notes[0][:90] if notes else 'no note'}; "
              f"{'resumed store equals the reference' if ok else 'DIFFERS: ' + diff}")
        shutil.rmtree(d, ignore_errors=True)
    print(f"bytes: {sum(oks)}/{len(oks)} trials fine ({counts['detected']} detected and "
          f"reported, {counts['harmless']} harmless, {counts['silent']} silent damage)")
    return oks


CASES = {"kill": case_kill, "disk": case_disk, "bytes": case_bytes}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--only", choices=tuple(CASES), action="append")
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--byte-trials", type=int, default=12)
    ap.add_argument("--wal-trials", type=int, default=4)
    ap.add_argument("--seed", type=int, default=12)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="floats-faults-"))
    try:
        ref, wall = _reference(args, work)
        results = []
        for name in args.only or tuple(CASES):
            print(f"{name}:")
            results += CASES[name](args, work, ref, wall)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"all: {sum(results)}/{len(results)} trials fine")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())

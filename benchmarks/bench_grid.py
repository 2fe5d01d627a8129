"""The full `paper` grid end to end (13,230 runs): wall time, runs/s, simulated s per wall s.

    .venv/bin/python benchmarks/bench_grid.py                 # all cores, automatic batches
    .venv/bin/python benchmarks/bench_grid.py --workers 2 --batch-size 256 --repeat 2
    .venv/bin/python benchmarks/bench_grid.py --executor dask
    .venv/bin/python benchmarks/bench_grid.py --profile       # where one worker's time goes

Each repeat sails the whole grid into a fresh temporary store (planning, batching, sailing,
writing, exactly what `floats run --preset paper` does) and reports its numbers; the floor is
60 s on a 2-core machine. ``--profile`` runs a sample of batches in-process under cProfile and
prints the functions that take the time (the sim / engine / controller hot paths).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import shutil
import sys
import tempfile
import time
from pathlib import Path

FLOOR_S = 60.0


def bench(args) -> list[float]:
    from floats.experiment.runner import run_experiment
    from floats.experiment.spec import load_preset

    spec = load_preset(args.preset)
    walls = []
    for i in range(args.repeat):
        out = Path(tempfile.mkdtemp(prefix="floats-bench-"))
        try:
            t0 = time.perf_counter()
            s = run_experiment(spec, out, executor=args.executor, workers=args.workers,
                               batch_size=args.batch_size)
            wall = time.perf_counter() - t0
        finally:
            shutil.rmtree(out, ignore_errors=True)
        walls.append(wall)
        print(f"[{i + 1}/{args.repeat}] {args.preset}: {s.written} runs ({s.failed} failed) in "
              f"{wall:.2f} s wall: {s.written / wall:.1f} runs/s, "
              f"{s.simulated_s / wall:,.0f} simulated s per wall s "
              f"({s.simulated_s:,.0f} simulated s; executor {s.executor}, {s.workers} workers, "
              f"{s.batches} batches of <= {s.batch_size})", flush=True)
    best = min(walls)
    verdict = "PASS" if best <= FLOOR_S else "FAIL"
    print(f"best of {len(walls)}: {best:.2f} s (floor {FLOOR_S:.0f} s: {verdict})")
    return walls


def profile(args) -> None:
    """Profile a sample (one batch per controller) in this process."""
    from floats.experiment.executors import sail_batch
    from floats.experiment.runner import _task, auto_batch_size, make_batches
    from floats.experiment.spec import load_preset, plan_runs

    spec = load_preset(args.preset)
    plans = [p for p in plan_runs(spec) if not p.keep_trace]
    batches = make_batches(plans, args.batch_size or auto_batch_size(len(plans), 2))
    sample, seen = [], set()
    for b in batches:
        if b[0].controller not in seen:
            seen.add(b[0].controller)
            sample.append(b)
    sail_batch(_task(0, spec, sample[0][:2], None))  # warm up numba / caches
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    n = 0
    for i, b in enumerate(sample):
        n += len(sail_batch(_task(i, spec, b, None)).rows)
    prof.disable()
    wall = time.perf_counter() - t0
    print(f"profiled {n} runs in {len(sample)} batches in {wall:.2f} s "
          f"({n / wall:.1f} runs/s on one core)")
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(args.top)
    print(buf.getvalue())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--executor", choices=("local", "dask"), default="local")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--batch-size", type=int, default=None)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args(argv)
    if args.profile:
        profile(args)
        return 0
    walls = bench(args)
    return 0 if min(walls) <= FLOOR_S else 1


if __name__ == "__main__":
    sys.exit(main())

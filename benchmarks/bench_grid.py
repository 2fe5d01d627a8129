"""The paper grid end to end: wall time, runs/s, simulated s per wall s, and where it goes.

    .venv/bin/python benchmarks/bench_grid.py                 # the study grid, then both designs
    .venv/bin/python benchmarks/bench_grid.py --repeat 3      # best of 3
    .venv/bin/python benchmarks/bench_grid.py --workers 2 --batch-size 256
    .venv/bin/python benchmarks/bench_grid.py --executor dask
    .venv/bin/python benchmarks/bench_grid.py --profile       # where one worker's time goes

The measured grid is the `paper` preset for design `tuned` only (7 controllers x 7 courses x 9
winds x 30 replicates = 13,230 runs, Tracksail readings: the study's grid); its floor is 2.5 s
of wall time on a 2-core machine (issue 13). The second line is the whole `paper` preset (both
designs, 26,460 runs), reported without a floor (``--design all`` measures only that one,
``--no-both`` only the first). Each repeat sails the grid into a fresh temporary store
(planning, batching, sailing, writing, exactly what `floats run` does) and prints its numbers
and the phases of ``run_experiment`` (store opened and grid planned, batches built, first batch
stored, all store writes, final commit). ``--profile`` runs a sample of batches in-process under
cProfile and prints the functions that take the time (the sim / engine / controller hot paths).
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

FLOOR_S = 2.5  # the study grid (one design, 13,230 runs) on 2 cores


def grid_spec(preset: str, design: str):
    """The preset, or the preset for one design (``design`` a name; ``all``: as it is)."""
    from floats.experiment.spec import _parse_toml_text, parse_spec, preset_text

    data = _parse_toml_text(preset_text(preset), f"preset {preset}")
    if design != "all":
        data["designs"] = [design]
    return parse_spec(data, default_name=preset)


def bench(args, design: str) -> tuple[list[float], int]:
    from floats.experiment.runner import run_experiment

    spec = grid_spec(args.preset, design)
    what = f"{args.preset}" + ("" if design == "all" else f" (design {design})")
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
        print(f"[{i + 1}/{args.repeat}] {what}: {s.written} runs ({s.failed} failed) in "
              f"{wall:.2f} s wall: {s.written / wall:.1f} runs/s, "
              f"{s.simulated_s / wall:,.0f} simulated s per wall s "
              f"({s.simulated_s:,.0f} simulated s; executor {s.executor}, {s.workers} workers, "
              f"{s.batches} batches of <= {s.batch_size})", flush=True)
        phases = getattr(s, "phases", ())  # (older floats: none)
        if phases:
            print("      phases: " + ", ".join(f"{k} {v:.2f} s" for k, v in phases)
                  + f"; CPU: sailing {s.sail_cpu_s:.2f} s (all workers), this process "
                  f"{s.main_cpu_s:.2f} s", flush=True)
    return walls, spec.n_runs


def profile(args) -> None:
    """Profile a sample (one batch per controller) in this process."""
    from floats.experiment.executors import sail_batch
    from floats.experiment.runner import _task, auto_batch_size, make_batches
    from floats.experiment.spec import plan_runs

    spec = grid_spec(args.preset, args.design)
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
    ap.add_argument("--design", default="tuned",
                    help="the one design to sail (default tuned); all = the preset as it is")
    ap.add_argument("--no-both", action="store_true",
                    help="skip the second line (the preset with all its designs)")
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
    walls, n_runs = bench(args, args.design)
    best = min(walls)
    floored = args.preset == "paper" and args.design == "tuned"  # the floor's grid
    ok = best <= FLOOR_S or not floored
    floor = f" (floor {FLOOR_S:g} s: {'PASS' if ok else 'FAIL'})" if floored else ""
    print(f"best of {len(walls)}: {best:.2f} s, {n_runs / best:.0f} runs/s{floor}")
    if args.design != "all" and not args.no_both:
        both, n_both = bench(args, "all")
        print(f"best of {len(both)} (all designs, no floor): {min(both):.2f} s, "
              f"{n_both / min(both):.0f} runs/s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

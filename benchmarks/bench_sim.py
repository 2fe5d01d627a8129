"""Boat-ticks per second of the simulator (floors: >= 1e7 at 10^4 boats, one core (issue 3);
>= 6e7 (issue 25)).

Drives ``World`` with a scripted rudder and sail (a slow sinusoidal rudder sweep and the best-trim
sheet, recomputed once per simulated second as a 1 Hz controller would), on one core
(``os.sched_setaffinity(0, {0})``), and prints a table of boat-ticks per second for each batch
size. Kernels are compiled (and cached) before timing; each measurement is the best of
``--repeats`` runs, as wall time (the floor's measure) and as this process's CPU time (steadier
when other work shares the machine). Sensors are read at every ``step`` call. ``--parts``
also prints the CPU seconds of the loop's three parts (``World.sensors()``, the scripted
controller's numpy, ``World.step``), each the best over the repeats.

    .venv/bin/python benchmarks/bench_sim.py [--sizes 1 100 10000] [--seconds 60] [--repeats 3]
        [--model tracksail|dynamic] [--ticks-per-call 10] [--parts]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from floats.sim import STUDY_COURSES, WIND_CONFIGS, World


def make_world(n: int, model: str, seconds: float) -> World:
    courses = [STUDY_COURSES[i % 7] for i in range(n)]
    winds = [WIND_CONFIGS[i % 9] for i in range(n)]
    return World(courses, winds, list(range(n)), model=model, time_limit_s=seconds)


def run(n: int, model: str, seconds: float, ticks_per_call: int,
        parts: list | None = None) -> tuple[float, float, int]:
    """One timed run; with ``parts`` (a list) also appends the CPU seconds of sensors,
    controller and step (timing the parts adds a little to the totals)."""
    world = make_world(n, model, seconds)
    phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    steps = int(round(seconds / (world.dt_s * ticks_per_call)))
    boat_ticks = 0
    clock = time.process_time
    sense = ctl = stepping = 0.0
    t0 = time.perf_counter()
    c0 = clock()
    for k in range(steps):
        if parts is not None:
            a = clock()
        s = world.sensors()
        if parts is not None:
            b = clock()
        rudder = 60.0 * np.sin(0.05 * k + phase)
        theta = np.abs((s.wind_angle_deg + 180.0) % 360.0 - 180.0)
        sheet = np.maximum(0.0, theta - 90.0)
        boat_ticks += int(s.active.sum()) * ticks_per_call
        if parts is not None:
            c = clock()
        world.step(rudder, sheet, ticks=ticks_per_call)
        if parts is not None:
            d = clock()
            sense, ctl, stepping = sense + b - a, ctl + c - b, stepping + d - c
    elapsed = time.perf_counter() - t0
    cpu = clock() - c0
    if parts is not None:
        parts.append((sense, ctl, stepping))
    return elapsed, cpu, boat_ticks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 100, 10_000])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--model", default="tracksail", choices=["tracksail", "dynamic"])
    ap.add_argument("--ticks-per-call", type=int, default=10,
                    help="ticks per World.step call (10 = a 1 Hz controller at dt 0.1 s)")
    ap.add_argument("--parts", action="store_true",
                    help="also the CPU seconds of sensors(), the controller and step()")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})
    run(4, args.model, 2.0, args.ticks_per_call)  # compile / load the cached kernels

    print(f"model={args.model}  simulated {args.seconds:g} s per run  "
          f"ticks per step() call={args.ticks_per_call}  best of {args.repeats}  one core")
    print(f"{'boats':>8} {'boat-ticks':>12} {'wall s':>9} {'boat-ticks/s':>14} "
          f"{'cpu s':>9} {'per cpu s':>14}")
    for n in args.sizes:
        best = best_cpu = None
        parts: list | None = [] if args.parts else None
        for _ in range(args.repeats):
            elapsed, cpu, bt = run(n, args.model, args.seconds, args.ticks_per_call, parts)
            best = elapsed if best is None else min(best, elapsed)
            best_cpu = cpu if best_cpu is None else min(best_cpu, cpu)
        print(f"{n:>8} {bt:>12,} {best:>9.4f} {bt / best:>14,.0f} {best_cpu:>9.4f} "
              f"{bt / max(best_cpu, 1e-9):>14,.0f}")
        if parts:
            sense, ctl, stepping = (min(p[i] for p in parts) for i in range(3))
            print(f"{'':>8} cpu s: sensors() {sense:.4f}  controller {ctl:.4f}  "
                  f"step() {stepping:.4f}")


if __name__ == "__main__":
    main()

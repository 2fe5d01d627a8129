"""What a Tracksail-protocol client should score, sailed in-process (no sockets, no timing).

``floats sail`` steers on exact readings. A controller behind Tracksail's protocol sees integers:
``get compass`` (exact for the Tracksail boat, whose heading is an integer), ``get waypointdir``
(the bearing rounded to a whole degree) and ``get wind_dir``; and it sends whole degrees (the
rudder truncated, which keeps Tracksail's ``int(|r| / 10)`` turning exact; the sheet rounded).
:func:`integer_reading_run` sails floats sail's loop on those integer readings, so the effect of
the protocol's integers can be told apart from the effect of asynchronous timing:

    floats sail              exact readings, lock-step       (floats.control.simulate)
    integer_reading_run      integer readings, lock-step     (this module)
    floats control + serve   integer readings, asynchronous  (over TCP)

    .venv/bin/python -m floats.protocol.reference [--course single-25] [--controller t1]
                                                  [--fou 0] [--seed 0]

prints, per wind configuration, the RMSE on exact and on integer readings and their difference.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def integer_reading_run(controller="t1", course="single-25", wind="A", seed=0, fou=0.0,
                        rate_hz=1.0, time_limit_s=600.0, model="tracksail") -> dict:
    """RMSE (and finish) of one run steered on Tracksail's integer readings, lock-step."""
    from floats.control import ControllerSpec, make_rudder, sail_trim, ticks_per_step, wrap_180
    from floats.sim import World

    spec = controller if isinstance(controller, ControllerSpec) else ControllerSpec(
        kind=controller, fou=fou)
    k = ticks_per_step(rate_hz, 0.1)
    world = World(course, wind, [seed], model=model, time_limit_s=time_limit_s)
    rudder = make_rudder(spec, rate_hz)
    rudder.reset(1)
    s = world.sensors()
    sum_e2 = 0.0
    n = 0
    while s.active.any():
        compass = np.floor(s.heading_deg + 0.5) % 360
        bearing = np.floor(s.waypoint_bearing_deg + 0.5) % 360
        wind_angle = np.floor(s.wind_angle_deg + 0.5) % 360
        e = wrap_180(bearing - compass)
        r = np.trunc(rudder.step(e))
        sheet = np.round(sail_trim(wind_angle))
        sum_e2 += float(e[0]) ** 2
        n += 1
        world.step(r, sheet, ticks=k)
        s = world.sensors()
    finished = bool(s.finished[0])
    return {"rmse_deg": math.sqrt(sum_e2 / max(n, 1)), "finished": finished,
            "finish_time_s": float(s.time_s[0]) if finished else None, "n_steps": n,
            "distance_m": float(s.distance_m[0])}


def main(argv=None) -> int:
    from floats.control import ControllerSpec, RunSetup, simulate
    from floats.sim.wind import WIND_CONFIGS

    ap = argparse.ArgumentParser(description="RMSE on exact vs Tracksail's integer readings")
    ap.add_argument("--course", default="single-25")
    ap.add_argument("--controller", default="t1", choices=("t1", "it2", "pid"))
    ap.add_argument("--fou", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    spec = ControllerSpec(kind=args.controller, fou=args.fou)
    print(f"{args.course}, {spec.label}, seed {args.seed}")
    print("wind  exact_rmse  integer_rmse  difference")
    for w in WIND_CONFIGS:
        (exact,) = simulate(spec, [RunSetup(args.course, w, args.seed)])
        q = integer_reading_run(spec, args.course, w, args.seed)
        diff = 100.0 * (q["rmse_deg"] / exact.rmse_deg - 1.0)
        print(f"{w:>4}  {exact.rmse_deg:10.4f}  {q['rmse_deg']:12.4f}  {diff:+9.1f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""`floats control` against `floats serve`, compared with `floats sail --readings tracksail`.

For each case (controller x wind x course, seed 0) this starts `floats serve` on loopback,
steers it with `floats control` (which paces itself by the server's `get time`), and sails the
same run in-process with `floats sail --readings tracksail`. It prints, per case:

    sail_true      floats sail's RMSE of the true heading error
    sail_seen      floats sail's RMSE of the heading error the controller saw (integer readings)
    control        floats control's RMSE (the client sees only integer readings)
    serve          floats serve's RMSE of the true heading error, once per simulated second
    |control - sail_seen|  and  |serve - sail_true|

    python benchmarks/agreement_protocol.py [--speed 10] [--cases all|quick]

At a speed the client keeps up with (a tick of 0.1 s simulated lasts 10 ms of wall time at
--speed 10) the client reads each control step's sensors at the same tick as floats sail, so
control = sail_seen to rounding. Loopback only.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import threading


def _serve(course, wind, seed, speed):
    cmd = [sys.executable, "-m", "floats.cli", "serve", "--port", "0", "--speed", str(speed),
           "--course", course, "--wind", wind, "--seed", str(seed)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = [None]
    t = threading.Thread(target=lambda: line.__setitem__(0, proc.stderr.readline()), daemon=True)
    t.start()
    t.join(120)
    if not line[0] or "listening on" not in line[0]:
        proc.kill()
        raise SystemExit(f"server did not start: {line[0]!r}")
    port = int(line[0].split("listening on ")[1].split()[0].rsplit(":", 1)[1])
    return proc, port


def one_case(controller: list[str], course: str, wind: str, seed: int, speed: float) -> dict:
    sail = subprocess.run([sys.executable, "-m", "floats.cli", "sail", "--course", course,
                           "--wind", wind, "--seed", str(seed), "--readings", "tracksail",
                           "--json", "--controller", *controller],
                          capture_output=True, text=True, timeout=300)
    if sail.returncode != 0:
        raise SystemExit(sail.stderr)
    s = json.loads(sail.stdout)
    proc, port = _serve(course, wind, seed, speed)
    try:
        ctl = subprocess.run([sys.executable, "-m", "floats.cli", "control", "--port",
                              str(port), "--json", "--controller", *controller],
                             capture_output=True, text=True, timeout=600)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    c = json.loads(ctl.stdout) if ctl.stdout.strip() else {}
    summary = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
    return {"sail_true": s["rmse_deg"], "sail_seen": s["observed_rmse_deg"],
            "control": c.get("rmse_deg"), "serve": summary.get("bearing_rmse_deg"),
            "finished": (s["finished"], c.get("finished")), "rc": ctl.returncode,
            "steps": (s["n_steps"], c.get("n_steps"))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--cases", choices=("all", "quick"), default="all")
    args = ap.parse_args(argv)
    controllers = [["t1"], ["it2", "--fou", "10"]]
    winds = ["A", "D"]
    courses = ["single-25", "double-50"]
    if args.cases == "quick":
        controllers, winds, courses = controllers[:1], winds[:1], courses[:1]
    print(f"floats control on floats serve --speed {args.speed:g} vs floats "
          "sail --readings tracksail, seed 0")
    print(f"{'controller':<10} {'wind':<4} {'course':<10} {'sail_true':>10} {'sail_seen':>10} "
          f"{'control':>10} {'serve':>10} {'|ctl-seen|':>11} {'|srv-true|':>11} steps")
    worst = 0.0
    for ctl in controllers:
        for wind in winds:
            for course in courses:
                r = one_case(ctl, course, wind, 0, args.speed)
                d1 = abs(r["control"] - r["sail_seen"]) if r["control"] is not None else None
                d2 = abs(r["serve"] - r["sail_true"]) if r["serve"] is not None else None
                worst = max(worst, d1 or 0.0)
                name = " ".join(ctl[::2]) + ("" if len(ctl) == 1 else f" {ctl[-1]}")
                print(f"{name:<10} {wind:<4} {course:<10} {r['sail_true']:10.6f} "
                      f"{r['sail_seen']:10.6f} {r['control'] or float('nan'):10.6f} "
                      f"{r['serve'] or float('nan'):10.6f} "
                      f"{d1 if d1 is not None else float('nan'):11.2e} "
                      f"{d2 if d2 is not None else float('nan'):11.2e} "
                      f"{r['steps'][0]}/{r['steps'][1]}")
    print(f"largest |control - sail_seen|: {worst:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

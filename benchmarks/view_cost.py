"""What ``floats serve --view`` costs the server: the soak's requests/s without and with the view.

    .venv/bin/python benchmarks/view_cost.py                     # 3 pairs of rounds, 2 viewers
    .venv/bin/python benchmarks/view_cost.py --pairs 5 --viewers 4 --clients 20 --requests 1000

Each pair runs one round of ``benchmarks/soak_protocol.py``'s lock-step clients against a fresh
``floats serve --speed 10 --start now --on-end wait`` and one against the same server with
``--view`` and ``--viewers`` open event streams (each in its own process, reading every frame
like a browser tab would), in alternating order so that the machine's background load falls on
both alike. Reported: every round's requests/s and the server process's CPU time per 1,000
replies (from /proc: less sensitive than wall-clock throughput to other work on the machine),
the medians, their ratios, and the frame rate the viewers received. Exit code 1 if a reply was
lost or wrong, or if a viewer got < 10 frames/s. First (``--idle``), the server's CPU per wall
second while idle (no protocol client) without and with the view: the view's own cost.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from soak_protocol import soak  # noqa: E402

VIEWER = r"""
import sys, time, urllib.request
url, seconds = sys.argv[1], float(sys.argv[2])
n, t0 = 0, None
with urllib.request.urlopen(url + "events", timeout=10) as ev:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        line = ev.readline()
        if line.startswith(b"event: frame"):
            n += 1
            if t0 is None:
                t0 = time.monotonic()
print(n / (time.monotonic() - t0) if t0 and n > 1 else 0.0)
"""


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (/proc/PID/stat)."""
    import os

    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _server(view: bool):
    cmd = [sys.executable, "-m", "floats.cli", "serve", "--port", "0", "--speed", "10",
           "--start", "now", "--on-end", "wait", "--time-limit", "100000"]
    if view:
        cmd += ["--view", "--view-port", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    port = url = None
    while port is None or (view and url is None):
        line = proc.stderr.readline()
        if not line:
            raise RuntimeError("the server did not start")
        if m := re.search(r"listening on [\d.]+:(\d+)", line):
            port = int(m.group(1))
        if m := re.search(r"view at (\S+)", line):
            url = m.group(1)
    return proc, ("127.0.0.1", port), url


def _round(view: bool, args) -> dict:
    proc, address, url = _server(view)
    viewers = []
    try:
        soak(address, 2, 200)  # warm up
        if view:
            viewers = [subprocess.Popen([sys.executable, "-c", VIEWER, url, str(args.watch)],
                                        stdout=subprocess.PIPE, text=True)
                       for _ in range(args.viewers)]
            time.sleep(1.0)  # streams open and flowing
        c0 = cpu_s(proc.pid)
        res = soak(address, args.clients, args.requests, args.timeout)
        res["server_cpu_s"] = cpu_s(proc.pid) - c0
        res["server_cpu_ms_per_1k"] = 1000.0 * res["server_cpu_s"] / max(res["replies"], 1) * 1000
        res["view"] = view
        if view:
            rates = [float(v.communicate(timeout=args.watch + 30)[0] or 0.0) for v in viewers]
            res["viewer_frames_per_s"] = [round(r, 1) for r in rates]
        return res
    finally:
        for v in viewers:
            if v.poll() is None:
                v.kill()
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


def idle_cpu(view: bool, viewers: int, seconds: float) -> float:
    """Server CPU milliseconds per wall second with no protocol client (the boat sailing at
    x10, and with ``view`` the page's stream to ``viewers`` readers)."""
    proc, address, url = _server(view)
    vs = []
    try:
        if view:
            vs = [subprocess.Popen([sys.executable, "-c", VIEWER, url, str(seconds + 2.0)],
                                   stdout=subprocess.PIPE, text=True) for _ in range(viewers)]
        time.sleep(1.5)
        c0, t0 = cpu_s(proc.pid), time.monotonic()
        time.sleep(seconds)
        return 1000.0 * (cpu_s(proc.pid) - c0) / (time.monotonic() - t0)
    finally:
        for v in vs:
            v.kill()
        proc.terminate()
        proc.wait(10)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--viewers", type=int, default=2)
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--requests", type=int, default=1000, help="per client per round")
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--watch", type=float, default=None,
                    help="seconds each viewer reads (default: long enough for the round)")
    ap.add_argument("--idle", type=float, default=5.0,
                    help="seconds of the idle CPU measurement (0 = skip)")
    args = ap.parse_args(argv)
    if args.idle > 0:
        idle0 = idle_cpu(False, 0, args.idle)
        idle1 = idle_cpu(True, args.viewers, args.idle)
        print(f"idle server CPU (boat sailing, no protocol client): {idle0:.1f} ms per wall s "
              f"without the view, {idle1:.1f} ms with it and {args.viewers} viewers: the view "
              f"costs {idle1 - idle0:.1f} ms of CPU per second", flush=True)
    if args.pairs < 1:
        return 0
    if args.watch is None:
        probe = _round(False, argparse.Namespace(**{**vars(args), "requests": 200}))
        args.watch = max(3.0, 1.5 * args.clients * args.requests / probe["requests_per_s"])
    rows = []
    for k in range(args.pairs):
        order = (False, True) if k % 2 == 0 else (True, False)
        for view in order:
            r = _round(view, args)
            print(json.dumps(r), flush=True)
            rows.append(r)
    base = statistics.median(r["requests_per_s"] for r in rows if not r["view"])
    with_view = statistics.median(r["requests_per_s"] for r in rows if r["view"])
    rates = [f for r in rows if r["view"] for f in r["viewer_frames_per_s"]]
    cpu0 = statistics.median(r["server_cpu_ms_per_1k"] for r in rows if not r["view"])
    cpu1 = statistics.median(r["server_cpu_ms_per_1k"] for r in rows if r["view"])
    bad = sum(r["lost"] + r["wrong"] for r in rows)
    print(f"median requests/s: {base:.0f} without the view, {with_view:.0f} with it and "
          f"{args.viewers} viewers: ratio {with_view / base:.3f} "
          f"(cost {100 * (1 - with_view / base):+.1f} %); viewer frames/s min {min(rates):.1f}, "
          f"median {statistics.median(rates):.1f}; lost/wrong replies {bad}")
    print(f"median server CPU per 1,000 replies: {cpu0:.1f} ms without the view, {cpu1:.1f} ms "
          f"with it: ratio {cpu1 / cpu0:.3f} (requests/s the same CPU buys: "
          f"{100 * (cpu0 / cpu1 - 1):+.1f} %)")
    return 1 if bad or min(rates) < 10.0 else 0


if __name__ == "__main__":
    sys.exit(main())

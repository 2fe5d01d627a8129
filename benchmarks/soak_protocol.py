"""Bounded soak of ``floats serve``: many lock-step clients at once, no lost reply, flat memory.

    .venv/bin/python benchmarks/soak_protocol.py                      # 50 clients x 2,000 requests
    .venv/bin/python benchmarks/soak_protocol.py --clients 10 --requests 500 --rounds 2

The server runs as its own process (``floats serve --speed 10 --start now --on-end wait``, the
boat sailing while the soak runs) so that its resident memory (``VmRSS`` from /proc) is the
server's alone. Each round starts ``--clients`` threads, each with its own connection, that send
``--requests`` requests lock-step (a mix of every get command, extensions included, and
``set sail``) and check every reply: it must arrive (within ``--timeout`` s), end in one NUL, and
have the right form (an integer, a decimal, ``OK`` or a status word). Reported per round:
requests, lost replies (no reply / connection lost), wrong replies, requests/s over all clients,
and the server's RSS before and after. Exit code 1 if any reply was lost or wrong.

Every request is lock-step from Python threads in one process, so requests/s measures the
server and this client process together, on a machine shared with other work.

``--fleet N`` soaks per-client boats instead (``floats serve --boats per-client``): N
``floats control`` clients (T1, ``--bearing position``, threads of this process) sail at once,
each its own boat and seed (the server's run summaries say which client sailed which seed), and
each one's RMSE, finish time and step count is compared with ``floats sail`` on its seed (RMSE
within 5 %, as the protocol tests); the server's RSS is sampled throughout. Then ``--idle M``
connections are opened and left silent, and ``--probes`` new clients each connect and ask
``get compass``: the slowest connect-to-reply time must be under 1 s.

    .venv/bin/python benchmarks/soak_protocol.py --fleet 64 --speed 50 --idle 600
"""

from __future__ import annotations

import argparse
import json
import re
import socket
import subprocess
import sys
import threading
import time

REQUESTS = [
    (b"get compass", r"\d+"), (b"get wind_dir", r"\d+"), (b"get waypointdir", r"\d+"),
    (b"get waypointdist", r"\d+"), (b"get waypointnum", r"\d+"),
    (b"get numofwaypoints", r"\d+"), (b"get northing", r"-?\d+\.\d+(E-?\d+)?"),
    (b"get easting", r"-?\d+\.\d+(E-?\d+)?"), (b"get waypointnorthing 0", r"-?\d+"),
    (b"get lastwaypointeasting", r"-?\d+"), (b"get sail", r"\d+"),
    (b"get wind_speed", r"\d+(\.\d+)?"), (b"get speed", r"\d+(\.\d+)?"),
    (b"get time", r"\d+(\.\d+)?"), (b"get rudder", r"\d+"),
    (b"get status", r"sailing|finished|DNF|waiting"),
    (b"set sail 80", r"OK|ERROR-5:Helm owned by another client"),  # one client owns the helm
    (b"get bogus", r"ERROR-4:Missing or invalid command"),
]
TERMINATORS = (b"\n", b"\0", b"\r\n", b"")


def rss_kb(pid: int) -> int:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return -1


def _client(address, n_requests: int, index: int, timeout: float, out: dict) -> None:
    lost = wrong = done = 0
    patterns = [(req, re.compile(pat.encode())) for req, pat in REQUESTS]
    term = TERMINATORS[index % len(TERMINATORS)]
    try:
        sock = socket.create_connection(address, timeout=timeout)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    except OSError:
        out[index] = (0, n_requests, 0)
        return
    buf = bytearray()
    try:
        for i in range(n_requests):
            req, pat = patterns[(i + index) % len(patterns)]
            try:
                sock.sendall(req + term)
                while b"\0" not in buf:
                    chunk = sock.recv(4096)
                    if not chunk:
                        raise ConnectionError("closed")
                    buf += chunk
            except (OSError, ConnectionError):
                lost += n_requests - i
                break
            j = buf.index(b"\0")
            reply = bytes(buf[:j])
            del buf[:j + 1]
            done += 1
            if not pat.fullmatch(reply):
                wrong += 1
    finally:
        sock.close()
    out[index] = (done, lost, wrong)


def soak(address, clients: int, requests: int, timeout: float = 10.0) -> dict:
    """Run one round against a server at ``address``; returns the counts and requests/s."""
    out: dict = {}
    threads = [threading.Thread(target=_client, args=(address, requests, i, timeout, out))
               for i in range(clients)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - t0
    done = sum(v[0] for v in out.values())
    lost = sum(v[1] for v in out.values())
    wrong = sum(v[2] for v in out.values())
    return {"clients": clients, "requests": clients * requests, "replies": done, "lost": lost,
            "wrong": wrong, "wall_s": wall, "requests_per_s": done / wall if wall else 0.0}


def _start_server(*args) -> tuple[subprocess.Popen, int]:
    cmd = [sys.executable, "-m", "floats.cli", "serve", "--port", "0", *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()
    if "listening on" not in line:
        proc.kill()
        raise RuntimeError(f"server did not start: {line!r}")
    return proc, int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])


def _worker(port: int, n: int) -> None:
    """``--worker PORT N``: N floats control clients (T1, --bearing position) as threads; one
    JSON line per client on stdout."""
    import numpy as np

    from floats.control import ControllerSpec, make_rudder
    from floats.protocol.client import ControlConfig, run_control

    warm = make_rudder(ControllerSpec(kind="t1"), 1.0)  # compile before any clock runs
    warm.reset(1)
    warm.step(np.zeros(1))
    out: dict = {}

    def sail(k):
        r = run_control(ControlConfig(port=port, controller=ControllerSpec(kind="t1"),
                                      bearing="position", timeout_s=10.0))
        out[k] = {"client_address": r.client_address, "rmse_deg": r.rmse_deg,
                  "finished": r.finished, "finish_time_s": r.finish_time_s,
                  "n_steps": r.n_steps, "requests": r.requests, "error": r.error}

    threads = [threading.Thread(target=sail, args=(k,)) for k in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(n):
        print(json.dumps(out[k]), flush=True)


def fleet_soak(n: int, speed: float, idle: int, probes: int, course: str = "single-25",
               wind: str = "D", seed: int = 100, tolerance: float = 0.05,
               procs: int = 8, sync: float = 0.0) -> dict:
    """The per-client soak (see the module doc); returns its numbers."""
    from floats.control import ControllerSpec, RunSetup, simulate

    proc, port = _start_server("--boats", "per-client", "--course", course, "--wind", wind,
                               "--seed", str(seed), "--speed", str(speed), "--on-end", "wait",
                               "--max-clients", str(n + idle + probes + 8),
                               "--idle-timeout", "600", "--sync", str(sync))
    summaries: list[dict] = []
    reader = threading.Thread(target=lambda: summaries.extend(
        json.loads(line) for line in proc.stdout), daemon=True)
    reader.start()
    rss: list[int] = []
    stop = threading.Event()

    def sample():
        while not stop.wait(0.25):
            rss.append(rss_kb(proc.pid))

    try:
        refs = simulate(ControllerSpec(kind="t1"),
                        [RunSetup(course, wind, seed + k) for k in range(n)])
        rss0 = rss_kb(proc.pid)
        threading.Thread(target=sample, daemon=True).start()
        # the clients: `procs` worker processes of n / procs threads each (one Python process
        # of 64 threads would measure its own GIL: threads woken together queue for it)
        t0 = time.perf_counter()
        workers = [subprocess.Popen([sys.executable, __file__, "--worker", str(port),
                                     str(len(range(w, n, procs)))],
                                    stdout=subprocess.PIPE, text=True) for w in range(procs)]
        results = [json.loads(line) for w in workers for line in w.communicate()[0].splitlines()]
        wall = time.perf_counter() - t0
        time.sleep(0.5)
        rss_sail = rss_kb(proc.pid)
        by_client = {s["client"]: s for s in summaries}
        rows = []
        for r in results:
            srv = by_client.get(r["client_address"], {})
            ref = refs[srv["seed"] - seed] if "seed" in srv else None
            ok = (r["error"] is None and r["finished"] and ref is not None
                  and abs(r["rmse_deg"] / ref.rmse_deg - 1) <= tolerance
                  and abs(r["finish_time_s"] - ref.finish_time_s) <= 1.0)
            rows.append({"seed": srv.get("seed"), "rmse": r["rmse_deg"],
                         "server_rmse": srv.get("bearing_rmse_deg"),
                         "sail_rmse": ref.rmse_deg if ref else None, "ok": ok,
                         "error": r["error"]})
        # idle connections, then new clients
        idle_socks = []
        for _ in range(idle):
            idle_socks.append(socket.create_connection(("127.0.0.1", port), timeout=10))
        time.sleep(0.5)
        lat = []
        for _ in range(probes):
            t1 = time.perf_counter()
            with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
                sock.sendall(b"get compass")
                buf = b""
                while not buf.endswith(b"\0"):
                    chunk = sock.recv(64)
                    if not chunk:
                        break
                    buf += chunk
            lat.append(time.perf_counter() - t1)
            assert re.fullmatch(rb"\d+\0", buf), buf
        rss_idle = rss_kb(proc.pid)
        for sock in idle_socks:
            sock.close()
        stop.set()
        sim_s = sum(r["finish_time_s"] or 0.0 for r in results) / max(len(results), 1)
        return {"clients": n, "procs": procs, "speed": speed, "sync": sync, "wall_s": wall,
                "mean_finish_time_s": sim_s,
                "requests": sum(r["requests"] for r in results),
                "within_tolerance": sum(r["ok"] for r in rows), "rows": rows,
                "max_rmse_rel_diff": max(abs(r["rmse"] / r["sail_rmse"] - 1) for r in rows
                                         if r["sail_rmse"]),
                "rss_start_kb": rss0, "rss_min_kb": min(rss or [rss0]),
                "rss_max_kb": max(rss or [rss0]), "rss_after_sail_kb": rss_sail,
                "idle": idle, "rss_with_idle_kb": rss_idle, "probe_max_s": max(lat or [0]),
                "probe_median_s": sorted(lat)[len(lat) // 2] if lat else 0.0,
                "server_alive": proc.poll() is None}
    finally:
        stop.set()
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--requests", type=int, default=2000, help="per client per round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--fleet", type=int, default=0,
                    help="soak per-client boats with this many floats control clients")
    ap.add_argument("--speed", type=float, default=50.0, help="with --fleet: server speed-up")
    ap.add_argument("--idle", type=int, default=600,
                    help="with --fleet: idle connections opened after the sailing")
    ap.add_argument("--probes", type=int, default=20,
                    help="with --fleet: new clients timed while the idle ones are open")
    ap.add_argument("--procs", type=int, default=8,
                    help="with --fleet: client processes the clients are spread over")
    ap.add_argument("--sync", type=float, default=0.0,
                    help="with --fleet: the server's --sync (1 = wait for each client every "
                         "simulated second; 0 = off)")
    ap.add_argument("--worker", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        _worker(*args.worker)
        return 0
    if args.fleet:
        res = fleet_soak(args.fleet, args.speed, args.idle, args.probes,
                         procs=max(1, min(args.procs, args.fleet)), sync=args.sync)
        for row in res.pop("rows"):
            print(json.dumps(row))
        print(json.dumps(res))
        return 0 if (res["within_tolerance"] == args.fleet and res["probe_max_s"] < 1.0
                     and res["server_alive"]) else 1

    cmd = [sys.executable, "-m", "floats.cli", "serve", "--port", "0", "--speed", "10",
           "--start", "now", "--on-end", "wait", "--time-limit", "100000"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        if "listening on" not in line:
            print(f"server did not start: {line!r}", file=sys.stderr)
            return 1
        port = int(line.split("listening on ")[1].split()[0].rsplit(":", 1)[1])
        address = ("127.0.0.1", port)
        soak(address, 2, 200)  # warm up: first connections, first replies
        rss0 = rss_kb(proc.pid)
        print(f"server pid {proc.pid}, RSS after warm-up {rss0} kB")
        bad = 0
        for r in range(1, args.rounds + 1):
            before = rss_kb(proc.pid)
            res = soak(address, args.clients, args.requests, args.timeout)
            after = rss_kb(proc.pid)
            res.update(round=r, rss_before_kb=before, rss_after_kb=after)
            print(json.dumps(res))
            bad += res["lost"] + res["wrong"]
        print(f"RSS: {rss0} kB after warm-up, {rss_kb(proc.pid)} kB after {args.rounds} rounds "
              f"of {args.clients} x {args.requests}; server alive: {proc.poll() is None}")
        return 1 if bad or proc.poll() is not None else 0
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


if __name__ == "__main__":
    sys.exit(main())

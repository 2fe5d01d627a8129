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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--requests", type=int, default=2000, help="per client per round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=10.0)
    args = ap.parse_args(argv)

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

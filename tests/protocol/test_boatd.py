"""floats as a boatd behaviour against a fake boatd (no boatd install needed): the HTTP client,
the readings it trusts, which waypoints win, and the faults (one line, exit 1, rudder centred).
The real daemon: test_boatd_daemon.py."""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from floats.cli import main
from floats.errors import FloatsError
from floats.protocol.boatd import (
    BoatdClient,
    BoatdControlConfig,
    BoatdError,
    check_url,
    parse_boat,
    run_boatd_control,
)
from floats.sim import geo


class FakeBoatd:
    """A loopback HTTP server answering like boatd 3.2.0, with a boat that sails north at
    5 m/s in wall time (heading from the last rudder), and faults the test switches on."""

    def __init__(self, waypoints=((0.0, 250.0),)):
        self.posts: list[tuple[str, object]] = []
        self.waypoints = [list(geo.to_latlon(x, y)) for x, y in waypoints]
        self.fault: str | None = None  # "http500", "nan", "text", "frozen", "hang"
        self.fault_after = 0  # GET /boat requests answered normally first
        self.boat_gets = 0
        self.t0 = time.monotonic()
        self.heading = 0.0
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):  # quiet
                pass

            def _send(self, obj, code=200):
                body = json.dumps(obj).encode()
                self.send_response(code)
                self.send_header("Content-Type", "application/JSON")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def do_GET(self):
                if self.path == "/":
                    return self._send({"boatd": {"version": 1.3}})
                if self.path == "/waypoints":
                    return self._send({"waypoints": fake.waypoints, "home": None,
                                       "current": None})
                if self.path == "/boat":
                    fake.boat_gets += 1
                    faulty = fake.fault is not None and fake.boat_gets > fake.fault_after
                    if faulty and fake.fault == "http500":
                        return self._send("500", 500)
                    if faulty and fake.fault == "hang":
                        time.sleep(3.0)
                    t = time.monotonic() - fake.t0
                    if faulty and fake.fault == "frozen":
                        t = 0.5
                    lat, lon = geo.to_latlon(0.0, 5.0 * t)
                    heading = fake.heading if not (faulty and fake.fault == "frozen") else 1.0
                    if faulty and fake.fault == "nan":
                        heading = math.nan
                    if faulty and fake.fault == "text":
                        heading = "north"
                    return self._send({"heading": heading,
                                       "wind": {"apparent": 180.0,
                                                "absolute": 180.0 - heading
                                                if isinstance(heading, float) else 0,
                                                "speed": 13.6},
                                       "position": [lat, lon], "active": False})
                return self._send("404 - attribute not found", 404)

            def do_POST(self):
                n = int(self.headers.get("content-length"))
                data = json.loads(self.rfile.read(n))
                fake.posts.append((self.path, data.get("value")))
                if fake.fault == "hang" and fake.boat_gets > fake.fault_after:
                    time.sleep(3.0)
                if self.path == "/rudder":
                    fake.heading = (fake.heading + float(data["value"]) / 10.0) % 360.0
                self._send({"result": None})

        class Server(ThreadingHTTPServer):
            def handle_error(self, request, client_address):  # a client gone: quiet
                pass

        self.httpd = Server(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()

    def rudders(self) -> list[float]:
        return [v for p, v in self.posts if p == "/rudder"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _config(url, **kw):
    base = dict(url=url, rate_hz=20.0, timeout_s=1.0, retries=1, connect_wait_s=0.5,
                time_limit_s=60.0)
    base.update(kw)
    return BoatdControlConfig(**base)


def test_parse_boat_trusts_apparent_as_the_true_wind():
    # boatd 3.2.0 swaps its fields: "apparent" is the driver's absolute wind direction
    r = parse_boat({"heading": 30.0, "wind": {"apparent": 200.0, "absolute": 170.0,
                                               "speed": 10.0}, "position": [52.4, -4.1]})
    assert (r.heading_deg, r.wind_dir_deg, r.wind_speed_kn) == (30.0, 200.0, 10.0)
    assert parse_boat({"heading": 360.0, "wind": {"apparent": -20.0, "speed": -1},
                       "position": [52.4, -4.1]}).heading_deg == 0.0
    with pytest.raises(BoatdError, match="heading"):
        parse_boat({"heading": float("nan"), "wind": {"apparent": 0}, "position": [0, 0]})
    with pytest.raises(BoatdError, match="latitude"):
        parse_boat({"heading": 1, "wind": {"apparent": 0}, "position": [91, 0]})
    with pytest.raises(BoatdError, match="position"):
        parse_boat({"heading": 1, "wind": {"apparent": 0}, "position": None})


def test_check_url():
    assert check_url("http://127.0.0.1:2222/boat") == "http://127.0.0.1:2222"
    assert check_url("http://localhost") == "http://localhost:2222"
    for bad in ("ftp://x:1", "127.0.0.1:2222", "http://:80", "http://h:99999"):
        with pytest.raises(FloatsError, match="--boatd"):
            check_url(bad)


def test_boatd_not_running_is_one_error_without_steering():
    url = f"http://127.0.0.1:{_free_port()}"
    res = run_boatd_control(_config(url))
    assert not res.connected and "cannot reach boatd" in res.error
    with pytest.raises(BoatdError, match="cannot reach"):
        BoatdClient(url, retries=0).get("/boat")


def test_cli_boatd_not_running(capsys):
    code = main(["control", "--boatd", f"http://127.0.0.1:{_free_port()}",
                 "--connect-wait", "0.3", "--retries", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert err[0].startswith("floats control: error: stopped: cannot reach boatd")
    assert "Traceback" not in err[0]


@pytest.mark.parametrize("fault, words", [
    ("http500", "HTTP 500"),
    ("nan", "nonsense heading"),
    ("text", "nonsense heading"),
    ("frozen", "have not changed"),
])
def test_faults_end_with_the_rudder_centred(fault, words, capsys):
    with FakeBoatd() as fake:
        fake.fault, fake.fault_after = fault, 8
        code = main(["control", "--boatd", fake.url, "--course", "single-25",
                     "--rate-hz", "20", "--timeout", "1", "--retries", "1",
                     "--stall-timeout", "0.4", "--gain", "3"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 1 and len(err) == 1, err
        assert err[0].startswith("floats control: error: stopped after ") and words in err[0]
        rudders = fake.rudders()
        assert len(rudders) >= 8 and any(r != 0.0 for r in rudders[:-1])
        assert rudders[-1] == 0.0  # the last command boatd got: rudder centred


def test_a_hung_boatd_is_one_line_saying_the_rudder_could_not_be_centred():
    with FakeBoatd() as fake:
        fake.fault, fake.fault_after = "hang", 5
        res = run_boatd_control(_config(fake.url, course="single-25", retries=0,
                                        timeout_s=0.3))
        assert res.connected and res.error and "lost boatd" in res.error
        assert "could not centre the rudder" in res.error and "\n" not in res.error


def test_waypoints_from_boatd_or_course(capsys):
    # boatd's waypoint 22 m north (reached in ~1.5 s of fake sailing); --course wins over it
    with FakeBoatd(waypoints=((0.0, 22.0),)) as fake:
        res = run_boatd_control(_config(fake.url, rate_hz=10.0))
        assert res.error is None and res.finished, res.error
        assert res.params["waypoints"] == "boatd" and res.params["transport"] == "boatd"
        assert res.clock == "wall" and fake.rudders()[-1] == 0.0
        res = run_boatd_control(_config(fake.url, course="single-25", time_limit_s=0.5))
        assert res.params["waypoints"] == "course single-25" and res.dnf
        assert res.error is None


def test_no_waypoints_anywhere_is_a_usage_error(capsys):
    with FakeBoatd(waypoints=()) as fake:
        code = main(["control", "--boatd", fake.url])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "--course" in err[0]


@pytest.mark.parametrize("argv, field", [
    (["--course", "single-25"], "--course"),
    (["--readings", "tracksail"], "--readings"),
    (["--boatd", "--host", "10.0.0.1"], "--host"),
    (["--boatd", "ftp://x"], "--boatd"),
    (["--boatd", "--course", "single-7"], "--course"),
])
def test_control_usage_errors(argv, field, capsys):
    code = main(["control", *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and field in err[0], err


def test_tracksail_readings_send_whole_degrees():
    with FakeBoatd() as fake:
        res = run_boatd_control(_config(fake.url, course="single-25", readings="tracksail",
                                        time_limit_s=1.0, controller=None))
        assert res.error is None and res.params["readings"] == "tracksail"
        assert all(float(v).is_integer() for p, v in fake.posts)


def test_the_cli_knows_boatds_default_url_without_importing_the_protocol():
    """The CLI's copy of the default URL is the client's, and building the parsers (every
    floats command does) imports no part of floats.protocol."""
    import subprocess
    import sys

    from floats.cli import boatd as cli_boatd
    from floats.protocol import boatd

    assert cli_boatd.DEFAULT_URL == boatd.DEFAULT_URL
    code = ("import sys\nfrom floats.cli import build_parser\nbuild_parser()\n"
            "print(sorted(m for m in sys.modules if m.startswith('floats.protocol')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"

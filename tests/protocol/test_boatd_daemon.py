"""The real boatd daemon (floats[boatd]) with floats' driver, as a process on a free loopback
port: floats control --boatd sails single-25 to the finish and agrees with floats sail; the
config in docs/boatd.md works; boatd's own client steers floats' boat; a hung daemon is one line,
exit 1. Skipped, with the reason, where boatd cannot be imported (Python >= 3.12)."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from floats.protocol.boatd_launch import boatd_unavailable, driver_file

REASON = boatd_unavailable()
pytestmark = pytest.mark.skipif(REASON is not None, reason=str(REASON))

DOCS = Path(__file__).resolve().parents[2] / "docs" / "boatd.md"
FLOATS = [sys.executable, "-m", "floats.cli"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str, path: str, timeout: float = 2.0):
    with urllib.request.urlopen(url + path, timeout=timeout) as r:
        return json.loads(r.read())


class Daemon:
    """``floats boatd ARGS`` as a process; waits until boatd answers GET /."""

    def __init__(self, args, port):
        self.url = f"http://127.0.0.1:{port}"
        self.proc = subprocess.Popen(FLOATS + ["boatd", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while True:
            try:
                assert "boatd" in _get(self.url, "/", 0.5)
                return
            except (OSError, AssertionError):
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    out, err = self.stop()
                    pytest.fail(f"boatd did not start: {err[-2000:]}")
                time.sleep(0.1)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.communicate()


@pytest.fixture
def port():
    return _free_port()


def test_lock_step_run_agrees_with_floats_sail(port):
    from floats.control import ControllerSpec, RunSetup, simulate
    from floats.sim import get_course, get_wind

    d = Daemon(["--course", "single-25", "--wind", "D", "--speed", "50", "--sync", "1",
                "--port", str(port)], port)
    try:
        run = subprocess.run(FLOATS + ["control", "--boatd", d.url, "--json"],
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        got = json.loads(run.stdout)
        snap = _get(d.url, "/floats")["result"]
    finally:
        out, err = d.stop()
    (want,) = simulate(ControllerSpec(), [RunSetup(get_course("single-25"), get_wind("D"), 0)])
    assert got["finished"] and got["waypoints"] == "boatd"
    assert got["clock"] == "driver, lock-step"
    # the same steps at the same instants; boatd drops rudder changes <= 0.2 deg and sheet
    # changes <= 1 deg, so the RMSE may differ in the last digits (measured: 2e-5 deg)
    assert got["n_steps"] == want.n_steps
    assert got["finish_time_s"] == pytest.approx(want.finish_time_s, abs=1e-6)
    assert got["rmse_deg"] == pytest.approx(want.rmse_deg, abs=0.01)
    # the behaviour left the rudder centred: the last command the driver received
    assert snap["status"] == "finished" and snap["last_rudder_deg"] == 0.0
    assert d.proc.returncode == 0, err[-2000:]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["finished"] and summary["course"] == "single-25"


def _docs_block(lang: str, first: str) -> str:
    m = re.search(rf"```{lang}\n({re.escape(first)}.*?)```", DOCS.read_text(), re.S)
    assert m, f"docs/boatd.md has no {lang} block starting {first!r}"
    return m.group(1)


def _docs_config(tmp_path, port) -> Path:
    yaml = _docs_block("yaml", "# boatd-config.yaml")
    yaml = re.sub(r"file: .*boatd_driver\.py", f"file: {driver_file()}", yaml)
    yaml = re.sub(r"port: \d+", f"port: {port}", yaml)
    yaml = re.sub(r"waypoint_file: .*", "waypoint_file: null", yaml)
    yaml = re.sub(r"speed: [\d.]+", "speed: 50", yaml)
    yaml = re.sub(r"sync_s: null", "sync_s: 1", yaml)
    path = tmp_path / "boatd-config.yaml"
    path.write_text(yaml)
    return path


def test_docs_config_python_example_and_boatds_own_client(tmp_path, port, capsys):
    boatdclient = pytest.importorskip("boatdclient", reason="python-boatdclient not installed")
    d = Daemon(["--config", str(_docs_config(tmp_path, port))], port)
    try:
        boat = boatdclient.Boat(boatdclient.Boatd(port=port))
        assert float(boat.heading) == 0.0
        assert tuple(boat.position) == pytest.approx((52.4, -4.1))
        assert 140 <= float(boat.wind.apparent) <= 220  # the true wind, from astern
        # the docs' Python example (waypoints from --course: this config has none)
        code = _docs_block("python", "from floats.control import ControllerSpec")
        exec(code.replace("http://127.0.0.1:2222", d.url), {})
        finished, rmse, clock = capsys.readouterr().out.strip().split(maxsplit=2)
        assert finished == "True" and clock == "driver, lock-step"
        from floats.control import ControllerSpec, RunSetup, simulate
        from floats.sim import get_course, get_wind

        (want,) = simulate(ControllerSpec(kind="it2", fou=20.0),
                           [RunSetup(get_course("single-25"), get_wind("D"), 0)])
        assert float(rmse) == pytest.approx(want.rmse_deg, abs=0.01)
        deadline = time.monotonic() + 5  # centred at the end (boatd's rudder thread passes
        while _get(d.url, "/floats")["result"]["last_rudder_deg"] != 0.0:  # it within 0.2 s)
            assert time.monotonic() < deadline
            time.sleep(0.02)
        boat.set_rudder(40)  # boatd's own client: the command reaches floats' driver
        deadline = time.monotonic() + 5
        while _get(d.url, "/floats")["result"]["last_rudder_deg"] != 40.0:
            assert time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        d.stop()


def test_a_hung_daemon_is_one_line(port):
    d = Daemon(["--course", "single-25", "--wind", "A", "--speed", "20", "--port", str(port)],
               port)
    try:
        ctl = subprocess.Popen(FLOATS + ["control", "--boatd", d.url, "--timeout", "0.5",
                                         "--retries", "0"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while _get(d.url, "/floats")["result"]["rudder_commands"] + \
                _get(d.url, "/floats")["result"]["sail_commands"] == 0:
            assert time.monotonic() < deadline
            time.sleep(0.1)
        os.kill(d.proc.pid, signal.SIGSTOP)  # boatd stops answering mid-run
        try:
            out, err = ctl.communicate(timeout=30)
        finally:
            os.kill(d.proc.pid, signal.SIGCONT)
        lines = err.strip().splitlines()
        assert ctl.returncode == 1 and len(lines) == 1, err
        assert lines[0].startswith("floats control: error: stopped after ")
        assert "lost boatd" in lines[0] and "Traceback" not in err
    finally:
        d.stop()


def test_a_stopped_behaviour_leaves_the_rudder_centred(port):
    # boatd ends a behaviour with SIGTERM: floats centres the rudder on the way out
    d = Daemon(["--course", "single-25", "--wind", "D", "--speed", "50", "--sync", "1",
                "--port", str(port)], port)
    try:
        # a rate that does not fit the driver's holds is a usage error, before any steering
        bad = subprocess.run(FLOATS + ["control", "--boatd", d.url, "--rate-hz", "3"],
                             capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and "--rate-hz: the driver holds" in bad.stderr
        ctl = subprocess.Popen(FLOATS + ["control", "--boatd", d.url, "--gain", "3"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while _get(d.url, "/floats")["result"]["last_rudder_deg"] in (None, 0.0):
            assert time.monotonic() < deadline and ctl.poll() is None
            time.sleep(0.02)
        ctl.send_signal(signal.SIGTERM)
        out, err = ctl.communicate(timeout=30)
        assert ctl.returncode == 130 and err.strip() == "floats control: interrupted", err
        deadline = time.monotonic() + 5
        while _get(d.url, "/floats")["result"]["last_rudder_deg"] != 0.0:
            assert time.monotonic() < deadline  # boatd's rudder thread passes it on in ~10 ms
            time.sleep(0.02)
    finally:
        d.stop()


def test_a_port_in_use_is_one_line_exit_1():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        run = subprocess.run(FLOATS + ["boatd", "--port", str(port)], capture_output=True,
                             text=True, timeout=120)
    assert run.returncode == 1 and "Traceback" not in run.stderr
    assert run.stderr.strip().splitlines()[-1] == (
        f"floats boatd: error: cannot listen on 127.0.0.1:{port}: the port is in use "
        "(another boatd?)")

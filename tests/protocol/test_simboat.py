"""SimBoat: the World behind floats serve, stepped by its own thread."""

from __future__ import annotations

import csv
import time

import pytest

from floats.errors import FloatsError
from floats.protocol.commands import respond
from floats.protocol.simboat import TRACE_COLUMNS, ServeConfig, SimBoat, run_log_path


def _wait(predicate, timeout=10.0):
    t_end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > t_end:
            raise AssertionError("condition not reached in time")
        time.sleep(0.005)


@pytest.mark.parametrize("kwargs, field", [
    (dict(model="boat"), "--model"), (dict(speed=0), "--speed"), (dict(speed=float("nan")),
                                                                    "--speed"),
    (dict(time_limit_s=-1), "--time-limit"), (dict(seed=-1), "--seed"),
    (dict(start="later"), "--start"), (dict(on_end="loop"), "--on-end"),
])
def test_config_errors_name_the_option(kwargs, field):
    with pytest.raises(FloatsError, match=field):
        ServeConfig(**kwargs)


def test_unknown_course_is_a_floats_error():
    with pytest.raises(FloatsError, match="course"):
        SimBoat(ServeConfig(course="single-7"))


def test_waits_for_a_client_then_sails_and_logs(tmp_path):
    log = tmp_path / "run.csv"
    boat = SimBoat(ServeConfig(speed=200, log_path=str(log), time_limit_s=20)).start()
    try:
        time.sleep(0.05)
        assert respond(b"get status", boat) == "waiting"
        assert respond(b"get time", boat) == "0"
        t0 = time.monotonic()
        boat.clients_changed(1)
        _wait(lambda: boat.state().time_s >= 2.0)
        # the clock never runs ahead of the schedule (speed x wall time)
        assert boat.state().time_s <= (time.monotonic() - t0) * 200 + 0.1 + 1e-9
        assert respond(b"get status", boat) == "sailing"
        assert respond(b"set rudder 90", boat) == "OK"
        assert respond(b"get rudder", boat) == "90"
        h0 = boat.state().heading_deg
        _wait(lambda: boat.state().heading_deg != h0)
        assert respond(b"set rudder 0", boat) == "OK"
        _wait(boat.ended.is_set, timeout=20)  # DNF at the 20 s limit
        assert respond(b"get status", boat) == "DNF"
    finally:
        boat.stop()
    (summary,) = boat.summaries
    assert summary["status"] == "DNF" and summary["finished"] is False
    with open(log) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == TRACE_COLUMNS
    times = [float(r[0]) for r in rows[1:]]
    assert times == [float(t) for t in range(21)]  # one row per simulated second, 0..20


def test_skipping_every_waypoint_finishes_and_wait_mode_starts_run_two(tmp_path):
    log = tmp_path / "s.csv"
    boat = SimBoat(ServeConfig(speed=100, start="now", on_end="wait",
                               log_path=str(log), seed=3)).start()
    try:
        boat.clients_changed(1)
        _wait(lambda: boat.state().time_s >= 1.0)
        assert respond(b"set waypoint 5", boat) == "OK"
        assert respond(b"get waypointnum", boat) == "1"
        assert respond(b"set waypoint 1", boat) == "OK"
        assert respond(b"get status", boat) == "finished"
        assert respond(b"get waypointnum", boat) == respond(b"get numofwaypoints", boat)
        _wait(lambda: len(boat.summaries) == 1)
        time.sleep(0.05)
        assert boat.run == 1  # the finished state stays while a client is connected
        boat.clients_changed(0)
        _wait(lambda: boat.run == 2)
        _wait(lambda: boat.state().time_s > 0)  # start="now": run 2 sails at once
    finally:
        boat.stop()
    first, second = boat.summaries
    assert first["finished"] and first["seed"] == 3 and first["run"] == 1
    assert second["status"] == "interrupted" and second["seed"] == 4
    assert run_log_path(str(log), 2).exists()
    assert run_log_path(str(log), 2).name == "s.run2.csv"


def test_sail_commands_reach_the_world():
    boat = SimBoat(ServeConfig(speed=100, start="now", wind="A")).start()
    try:
        assert respond(b"set sail 300", boat) == "OK"  # sheet 60, out to starboard
        t_set = boat.state().time_s  # (a loaded machine may have sailed a while already)
        _wait(lambda: boat.state().time_s >= t_set + 1.0)
        st = boat.state()
        assert st.sheet_deg == 60.0
        # wind from dead astern: the boom goes out as far as the sheet lets it
        assert respond(b"get sail", boat) in ("60", "300")
        assert respond(b"get wind_dir", boat) == "180"
        assert respond(b"get wind_speed", boat) == "7"
        assert float(respond(b"get speed", boat)) > 0
    finally:
        boat.stop()


def test_a_failing_simulation_is_reported_not_silent(monkeypatch):
    from floats.protocol import simboat
    from floats.protocol.server import serve

    def broken(self, ticks, log_every):
        raise ValueError("kernel exploded")

    monkeypatch.setattr(simboat.SimBoat, "_advance", broken)
    with pytest.raises(RuntimeError, match="kernel exploded"):
        serve(ServeConfig(start="now", speed=100), "127.0.0.1", 0, linger_s=0.1)


@pytest.mark.parametrize("kwargs, field", [
    (dict(model="boat"), "model"), (dict(speed=True), "speed"), (dict(seed=1.5), "seed"),
    (dict(time_limit_s=float("inf")), "time_limit_s"),
])
def test_serve_and_boatd_driver_refuse_the_same_settings(kwargs, field):
    """floats serve and boatd's driver check a boat's settings with one function: the same
    bad value is refused by both, each naming the field as its user writes it."""
    from floats.protocol.boatd_launch import DriverConfig

    flag = "--" + field.replace("_s", "").replace("_", "-")
    with pytest.raises(FloatsError, match=f"^{flag}: "):
        ServeConfig(**kwargs)
    with pytest.raises(FloatsError, match=rf"^floats\.{field}: "):
        DriverConfig(**kwargs)

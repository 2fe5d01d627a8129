"""A small version of benchmarks/soak_protocol.py: concurrent lock-step clients against a
server with the real simulated boat; every request gets its reply, of the right form."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from floats.protocol.server import TracksailServer
from floats.protocol.simboat import ServeConfig, SimBoat

_BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "soak_protocol.py"


def _soak_module():
    spec = importlib.util.spec_from_file_location("soak_protocol", _BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_small_soak_loses_no_reply():
    soak = _soak_module().soak
    boat = SimBoat(ServeConfig(speed=10, start="now", on_end="wait", time_limit_s=1000))
    srv = TracksailServer(boat, "127.0.0.1", 0, on_connect=boat.clients_changed,
                          on_disconnect=boat.clients_changed)
    with srv:
        boat.start()
        try:
            res = soak(srv.address, clients=8, requests=150)
        finally:
            boat.stop()
        assert res["lost"] == 0 and res["wrong"] == 0
        assert res["replies"] == 8 * 150
        assert srv.requests_served >= 8 * 150


def test_small_fleet_soak_every_boat_agrees_and_idle_clients_starve_nobody():
    """benchmarks/soak_protocol.py --fleet, small: 3 per-client boats at --speed 50 with
    --sync 1 each finish with floats sail's RMSE on their seed; then, with 100 idle connections
    open, new clients are answered within 1 s and the server's memory stays flat."""
    res = _soak_module().fleet_soak(3, 50.0, idle=100, probes=3, procs=1, sync=1.0)
    assert res["server_alive"] and res["within_tolerance"] == 3, res["rows"]
    assert res["probe_max_s"] < 1.0
    assert res["rss_max_kb"] - res["rss_start_kb"] < 20_000

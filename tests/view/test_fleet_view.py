"""The page with many boats (``floats serve --boats per-client``): each in its own colour with
its client's name, from a server snapshot (a stand-in fleet here, so the page is tested on its
own; tests/view/test_live_view.py sails real ones)."""

from __future__ import annotations

import math
import threading
import time
from types import SimpleNamespace

from floats.sim import get_course
from floats.view import SimBoatSource, ViewServer
from floats.view.live import boats_from_snapshot

from .browser import Browser
from .test_live_view import needs_chromium


class FakeFleet:
    """Three boats sailing north at different speeds, shaped like ``Fleet.snapshot()``."""

    def __init__(self, n=3):
        self.course = get_course("single-25")
        self.config = SimpleNamespace(course="single-25", wind="D", model="tracksail",
                                      speed=10.0)
        self.ended = threading.Event()
        self.n = n
        self.t0 = time.monotonic()

    def snapshot(self):
        t = (time.monotonic() - self.t0) * 10.0
        boats = []
        for i in range(self.n):
            y = min(t * (2.0 + i), 600.0)
            boats.append({"name": f"127.0.0.1:{40000 + i}", "run": i + 1, "seed": i,
                          "x_m": 10.0 * i, "y_m": y, "heading_deg": 5.0 * i,
                          "rudder_deg": -10.0 + 10 * i, "sheet_deg": 30.0 + 10 * i,
                          "wind_dir_deg": 180.0 + t % 40, "wind_speed_ms": 5.0,
                          "waypoint_index": 0 if y < 250 else 1 if y < 500 else 2,
                          "e_deg": 1.0 * i, "rmse_deg": None if t == 0 else 2.0 + i,
                          "time_s": t, "status": "sailing" if y < 500 else "finished"})
        return {"speed": 10.0, "course": "single-25", "radius_m": 15.0, "wind": "D",
                "waypoints": [list(w) for w in self.course.waypoints], "boats": boats}


def test_boats_from_snapshot_keep_every_field():
    f = FakeFleet()
    boats = boats_from_snapshot(f.snapshot())
    assert [b["name"] for b in boats] == ["127.0.0.1:40000", "127.0.0.1:40001",
                                          "127.0.0.1:40002"]
    assert len({b["id"] for b in boats}) == 3 and all(b["nwp"] == 2 for b in boats)
    src = SimBoatSource(f)
    assert "a boat per client" in src.meta()["title"]
    frame = src.frame()
    assert len(frame["boats"]) == 3 and frame["speed"] == 10.0 and not frame["ended"]
    assert all(b["rmse"] is None or math.isfinite(b["rmse"]) for b in frame["boats"])


@needs_chromium
def test_every_client_boat_in_its_own_colour_with_its_name():
    with ViewServer(live=SimBoatSource(FakeFleet()), port=0) as view, Browser() as br:
        br.goto(view.url)
        br.wait_for("document.querySelectorAll('#boats tbody tr').length === 3 && "
                    "+document.querySelector('#boats tbody tr:last-child').dataset.wp >= 1",
                    timeout=60)
        rows = br.eval("""Array.from(document.querySelectorAll('#boats tbody tr')).map(r => ({
            name: r.cells[0].textContent, colour: r.querySelector('.swatch').style.background,
            y: +r.dataset.y}))""")
        tracks = br.eval("Object.keys(floatsView.tracks).length")
        console = list(br.console)
    assert [r["name"] for r in rows] == ["127.0.0.1:40000", "127.0.0.1:40001",
                                         "127.0.0.1:40002"]
    assert len({r["colour"] for r in rows}) == 3
    assert rows[2]["y"] > rows[0]["y"] > 0
    assert tracks == 3
    assert not console, console

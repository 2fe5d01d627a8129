"""Live sources: what the view reads from a running ``floats serve``.

A live source has ``meta() -> dict`` (title, the server's asked speed-up, the courses by name:
``{"waypoints": [[x, y], ...], "start": [x, y], "radius": r}``) and ``frame() -> dict``
(``{"t": sim time, "speed": asked speed-up, "ended": bool, "boats": [boat, ...]}``), each boat a
dict with ``id, name, course, run, t, x, y, hdg, spd, wdir, wspd, wp, nwp, rud, sheet, e, rmse,
status`` (floats' conventions: metres, compass degrees, wind *from*; ``e`` = wrap(waypoint
bearing − heading); ``rmse`` over the server's 1-s log rows so far). Both are called from the
view's own thread, never from the simulation's; they only read snapshots, so the simulation is
never held up longer than copying two numbers under its lock.

:class:`SimBoatSource` adapts the server's boat (:class:`floats.protocol.simboat.SimBoat`). A
boat object that offers ``view_boats()`` (a list of such boat dicts, e.g. one per client) is
used through it; otherwise the one shared boat is the list's only entry.
"""

from __future__ import annotations

import math


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def course_dict(course) -> dict:
    return {"waypoints": [[float(x), float(y)] for x, y in course.waypoints],
            "start": [float(course.start_xy[0]), float(course.start_xy[1])],
            "radius": float(course.radius_m)}


def boat_dict(state, *, bid: str, name: str, course: str, run: int, rmse: float) -> dict:
    """One boat of a frame from a :class:`floats.protocol.commands.BoatState`."""
    e = (state.waypoint_bearing_deg - state.heading_deg + 180.0) % 360.0 - 180.0
    return {
        "id": bid, "name": name, "course": course, "run": int(run), "t": _num(state.time_s),
        "x": _num(state.x_m), "y": _num(state.y_m), "hdg": _num(state.heading_deg),
        "spd": _num(state.speed_ms), "wdir": _num(state.wind_dir_deg),
        "wspd": _num(state.wind_speed_ms), "wp": int(state.waypoint_index),
        "nwp": len(state.waypoints), "rud": _num(state.rudder_deg),
        "sheet": _num(state.sheet_deg), "e": _num(e), "rmse": _num(rmse),
        "status": state.status,
    }


class SimBoatSource:
    """The live source of ``floats serve``'s boat (see the module doc)."""

    def __init__(self, boat):
        self.boat = boat

    def meta(self) -> dict:
        b = self.boat
        cfg = b.config
        courses = getattr(b, "view_courses", None)
        courses = courses() if callable(courses) else {b.course.name: course_dict(b.course)}
        return {"title": f"floats serve: {cfg.course}, wind {cfg.wind}, {cfg.model} boat",
                "speed": float(cfg.speed), "courses": courses}

    def boats(self) -> list[dict]:
        b = self.boat
        many = getattr(b, "view_boats", None)
        if callable(many):
            return list(many())
        with b._lock:  # two numbers, consistent with each other
            sum_e2, rows, run = b._sum_e2, b._rows, b.run
        state = b.state()
        n = b.n_clients
        name = f"shared boat ({n} client{'s' if n != 1 else ''})"
        rmse = math.sqrt(sum_e2 / rows) if rows else math.nan
        return [boat_dict(state, bid="boat", name=name, course=b.course.name, run=run,
                          rmse=rmse)]

    def frame(self) -> dict:
        boats = self.boats()
        t = max((bd["t"] or 0.0 for bd in boats), default=0.0)
        return {"t": t, "speed": float(self.boat.config.speed),
                "ended": bool(self.boat.ended.is_set()), "boats": boats}

"""One simulated boat behind the protocol: a :class:`floats.sim.World` of one boat stepped in
wall-clock time by its own thread, with a trace log per run.

Pacing: tick k of a run (``dt_s`` = 0.1 s of simulated time) is due ``k · dt_s / speed`` wall
seconds after the run's clock started, so ``speed = 1`` is Tracksail's real time and
``speed = 50`` runs 50 times faster. A late thread catches up by stepping the missed ticks at
once (never more than ``max_lag_s`` of wall time: beyond that the schedule slips, and
``slips`` counts it), so simulated time never runs ahead of the schedule.

Commands from clients (``set_rudder``, ``set_sheet``, ``skip_waypoint``) take effect from the
next tick; reads (``state()``) return the snapshot made after the last tick, so every reply of
one request is consistent. A lock guards the world; the snapshot is swapped atomically.

Runs: the clock of a run starts when the first client connects (``start="connect"``, default) or
at once (``start="now"``). When the run ends (finished, DNF, or the last waypoint skipped) its
trace is closed and a summary is kept in ``summaries``; with ``on_end="wait"`` the final state
stays readable until every client has disconnected, then a new run (seed + 1) waits for the next
connection; with ``on_end="exit"`` the ``ended`` event is set for the server to shut down.
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import math
import queue
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from floats.errors import FloatsError

from .commands import (
    STATUS_DNF,
    STATUS_FINISHED,
    STATUS_SAILING,
    STATUS_WAITING,
    BoatState,
    boom_deg,
)

MODELS = ("tracksail", "dynamic")
STARTS = ("connect", "now")
SUMMARIES_KEPT = 1000  # runs' (per-client boats') summaries kept in memory, the latest ones
ON_END = ("exit", "wait")
# The trace: floats sail's columns (``floats.control.TRACE_FIELDS``), with the server's view of
# the desired heading (the waypoint bearing, the study's rule), then what only the server knows.
TRACE_COLUMNS = ("time_s", "x_m", "y_m", "heading_deg", "desired_heading_deg", "e_deg", "de_deg",
                 "rudder_deg", "sail_deg", "wind_dir_deg", "wind_speed_ms", "waypoint_index",
                 "speed_ms", "wind_angle_deg", "boom_deg", "waypoint_dist_m", "cross_track_m",
                 "distance_m", "status")


@dataclass(frozen=True)
class ServeConfig:
    """What ``floats serve`` simulates and how it paces and logs it."""

    course: str = "single-25"
    wind: str = "A"
    seed: int = 0
    model: str = "tracksail"
    speed: float = 1.0
    time_limit_s: float = 600.0
    dt_s: float = 0.1
    start: str = "connect"
    on_end: str = "exit"
    log_path: str | None = None
    log_every_s: float = 1.0
    max_lag_s: float = 0.5
    max_logs: int = 100  # runs (or per-client boats) that get a log file; later ones log nothing

    def __post_init__(self):
        check_boat_settings(self, ("speed", "time_limit_s", "dt_s", "log_every_s", "max_lag_s"),
                            lambda name: f"--{name.replace('_s', '').replace('_', '-')}")
        if self.start not in STARTS:
            raise FloatsError(f"--start: must be one of {', '.join(STARTS)}, got {self.start!r}")
        if isinstance(self.max_logs, bool) or not isinstance(self.max_logs, int) \
                or self.max_logs < 0:
            raise FloatsError(f"--max-logs: must be an integer >= 0, got {self.max_logs!r}")
        if self.on_end not in ON_END:
            raise FloatsError(f"--on-end: must be one of {', '.join(ON_END)}, "
                              f"got {self.on_end!r}")


def check_boat_settings(config, positive: tuple[str, ...], label) -> None:
    """The checks a simulated boat's settings share wherever they are given (``floats serve``'s
    :class:`ServeConfig`, boatd's driver section): ``model`` one of :data:`MODELS`, ``seed`` an
    integer >= 0, and each field named in ``positive`` a finite number > 0. ``label(field)`` is
    how the caller's user names the field (``--time-limit``, ``floats.time_limit_s``); a bad
    value raises :class:`FloatsError` with that name first."""
    if config.model not in MODELS:
        raise FloatsError(f"{label('model')}: unknown boat model {config.model!r} "
                          f"(known: {', '.join(MODELS)})")
    for name in positive:
        v = getattr(config, name)
        if (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                or v <= 0):
            raise FloatsError(f"{label(name)}: must be a finite number > 0, got {v!r}")
    if isinstance(config.seed, bool) or not isinstance(config.seed, int) or config.seed < 0:
        raise FloatsError(f"{label('seed')}: must be an integer >= 0, got {config.seed!r}")


def run_log_path(log_path: str | None, run: int) -> Path | None:
    """Run 1 logs to ``log_path``; run k > 1 to ``STEM.runK.SUFFIX`` beside it."""
    if log_path is None:
        return None
    p = Path(log_path)
    return p if run == 1 else p.with_name(f"{p.stem}.run{run}{p.suffix or '.csv'}")


class SimBoat:
    """The :class:`~floats.protocol.commands.BoatLink` of ``floats serve`` (see module doc)."""

    def __init__(self, config: ServeConfig):
        from floats.sim import geo
        from floats.sim.courses import get_course
        from floats.sim.wind import get_wind

        self.config = config
        self._geo = geo
        self.course = get_course(config.course)
        self.wind = get_wind(config.wind)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._clients_changed = threading.Condition()
        self.n_clients = 0
        self.ended = threading.Event()  # set when a run ends and on_end == "exit"
        # the latest SUMMARIES_KEPT summaries (memory stays flat under connection churn);
        # every one also goes to ``reports``, which floats serve drains to print it
        self.summaries: collections.deque[dict] = collections.deque(maxlen=SUMMARIES_KEPT)
        self.reports: queue.SimpleQueue[dict] = queue.SimpleQueue()
        self.slips = 0
        self.run = 0
        self._rudder = 0.0
        self._sheet = 0.0
        self._thread: threading.Thread | None = None
        self._run_open = False
        self.error: str | None = None  # set if the simulation thread failed
        # lock-step (boatd's driver with sync): the run holds at every sync_ticks-th tick until
        # release() (or hold_limit_s wall seconds); None: never holds (floats serve)
        self.sync_ticks: int | None = None
        self.hold_limit_s = 2.0
        self.held = False
        self._release = threading.Event()
        self._held_tick = -1
        self._new_run()
        # compile (or load) the boat kernels now, on a throwaway world, not on the first tick
        from floats.sim import World

        World(self.course, self.wind, [0], model=config.model, time_limit_s=1.0,
              dt_s=config.dt_s).step(0.0, 0.0, ticks=1)

    # --- BoatLink ---------------------------------------------------------------------------
    def state(self) -> BoatState:
        return self._snapshot

    def set_rudder(self, rudder_deg: float) -> None:
        with self._lock:
            self._rudder = float(rudder_deg)
            self._snapshot = self._amend(self._snapshot)

    def set_sheet(self, sheet_deg: float) -> None:
        with self._lock:
            self._sheet = float(sheet_deg)
            self._snapshot = self._amend(self._snapshot)

    def release(self) -> None:
        """Lock-step: let a run held at a sync instant go on to the next one."""
        self._release.set()

    def skip_waypoint(self) -> None:
        with self._lock:
            if self._snapshot.status == STATUS_WAITING:
                return
            self._world.skip_waypoint(True)
            self._snapshot = self._make_state()

    def snapshot(self) -> dict:
        """The boat for a live view, in the shape of :meth:`floats.protocol.fleet.Fleet.snapshot`
        (one boat, named ``shared``); thread-safe and cheap."""
        with self._lock:
            st = self._snapshot
            rows, sum_e2, prev_e = self._rows, self._sum_e2, self._prev_e
            run, seed = self.run, self._seed
        e = ((st.waypoint_bearing_deg - st.heading_deg + 180.0) % 360.0 - 180.0
             if math.isfinite(st.waypoint_bearing_deg) else prev_e)
        boat = {"name": "shared", "run": run, "seed": seed, "x_m": st.x_m, "y_m": st.y_m,
                "heading_deg": st.heading_deg, "rudder_deg": st.rudder_deg,
                "sheet_deg": st.sheet_deg, "wind_dir_deg": st.wind_dir_deg,
                "wind_speed_ms": st.wind_speed_ms, "waypoint_index": st.waypoint_index,
                "e_deg": e, "rmse_deg": math.sqrt(sum_e2 / rows) if rows else None,
                "time_s": st.time_s, "status": st.status}
        return {"speed": self.config.speed, "course": self.course.name,
                "waypoints": [list(w) for w in self.course.waypoints],
                "radius_m": float(self.course.radius_m), "wind": self.wind.name,
                "boats": [boat]}

    # --- connections (called by the server's I/O thread) -------------------------------------
    def clients_changed(self, n_clients: int) -> None:
        with self._clients_changed:
            self.n_clients = n_clients
            self._clients_changed.notify_all()

    # --- the simulation thread ----------------------------------------------------------------
    def start(self) -> SimBoat:
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="floats-sim", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        with self._clients_changed:
            self._clients_changed.notify_all()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        with self._lock:
            if self._run_open:  # interrupted mid-run: keep what was logged
                self._finish_run(interrupted=True)

    def _loop(self) -> None:
        try:
            self._run_loop()
        except Exception as exc:  # noqa: BLE001 - reported by serve(), never silent
            self.error = f"{type(exc).__name__}: {exc}"
            self.ended.set()

    def _run_loop(self) -> None:
        cfg = self.config
        tick_wall = cfg.dt_s / cfg.speed
        max_lag_ticks = max(1, int(cfg.max_lag_s / tick_wall))
        log_every = max(1, int(round(cfg.log_every_s / cfg.dt_s)))
        while not self._stop.is_set():
            if cfg.start == "connect":
                with self._clients_changed:
                    while self.n_clients == 0 and not self._stop.is_set():
                        self._clients_changed.wait(0.5)
            if self._stop.is_set():
                return
            with self._lock:
                self._run_open = True
                self._snapshot = self._make_state()
                self._log_row()
            t0 = time.monotonic()
            k = 0  # ticks stepped in this run
            done = self._world.done
            while not done and not self._stop.is_set():
                if self.sync_ticks is not None and self._world.tick % self.sync_ticks == 0 \
                        and self._world.tick != self._held_tick:
                    t0 += self._hold()  # the wait is no lag: the schedule moves on with it
                    continue
                due = int((time.monotonic() - t0) / tick_wall)  # ticks that should be done
                if due <= k:
                    self._stop.wait(max(0.0, t0 + (k + 1) * tick_wall - time.monotonic()))
                    continue
                lag = due - k
                if lag > max_lag_ticks:  # too far behind: slip the schedule
                    self.slips += 1
                    t0 += (lag - max_lag_ticks) * tick_wall
                    lag = max_lag_ticks
                if self.sync_ticks is not None:  # never step past the next sync instant
                    lag = min(lag, self.sync_ticks - self._world.tick % self.sync_ticks)
                with self._lock:
                    self._advance(lag, log_every)
                    done = self._world.done
                k += lag
            if self._stop.is_set():
                return
            with self._lock:
                self._finish_run()
            if cfg.on_end == "exit":
                self.ended.set()
                return
            with self._clients_changed:  # wait for everyone to leave, then a new run
                while self.n_clients > 0 and not self._stop.is_set():
                    self._clients_changed.wait(0.5)
            with self._lock:
                self._new_run()

    def _hold(self) -> float:
        """Lock-step: wait at this tick for release() (at most hold_limit_s); the wall seconds
        waited."""
        w0 = time.monotonic()
        with self._lock:
            self.held = True
        deadline = w0 + self.hold_limit_s
        while not self._stop.is_set() and not self._release.wait(0.05):
            if time.monotonic() >= deadline:
                break
        self._release.clear()
        with self._lock:
            self.held = False
            self._held_tick = self._world.tick
        return time.monotonic() - w0

    def _advance(self, ticks: int, log_every: int) -> int:
        """Step up to ``ticks`` ticks, logging a row at every ``log_every``-th tick and at the
        end; returns how many were stepped."""
        w = self._world
        done = 0
        while done < ticks and not w.done:
            to_row = log_every - (w.tick % log_every)
            k = min(ticks - done, to_row)
            w.step(self._rudder, self._sheet, ticks=k)
            done += k
            if w.tick % log_every == 0 or w.done:
                self._snapshot = self._make_state()
                self._log_row()
        if done and not (w.tick % log_every == 0 or w.done):
            self._snapshot = self._make_state()
        return done

    # --- state, runs and logs (lock held) ------------------------------------------------------
    def _new_run(self) -> None:
        from floats.sim import World

        cfg = self.config
        self.run += 1
        seed = cfg.seed + self.run - 1
        self._world = World(self.course, self.wind, [seed], model=cfg.model,
                            time_limit_s=cfg.time_limit_s, dt_s=cfg.dt_s)
        self._seed = seed
        self._rudder = 0.0
        self._sheet = 0.0
        self._prev_e = math.nan
        self._sum_e2 = 0.0
        self._sum_xte = 0.0
        self._rows = 0
        self._log = None
        self._log_file = None
        path = run_log_path(cfg.log_path, self.run) if self.run <= cfg.max_logs else None
        if path is not None:
            try:
                self._log_file = open(path, "w", newline="")  # noqa: SIM115 - closed at run end
            except OSError as exc:
                raise FloatsError(f"--log: cannot write {path}: {exc.strerror or exc}") from None
            self._log = csv.writer(self._log_file)
            self._log.writerow(TRACE_COLUMNS)
        self._log_path = path
        self._run_open = False
        self._snapshot = self._make_state(waiting=True)

    def _make_state(self, waiting: bool = False) -> BoatState:
        s = self._world.sensors()
        x, y = float(s.x_m[0]), float(s.y_m[0])
        lat, lon = self._geo.to_latlon(x, y)
        wind_angle = float(s.wind_angle_deg[0])
        if waiting:
            status = STATUS_WAITING
        elif bool(s.dnf[0]):
            status = STATUS_DNF
        elif bool(s.finished[0]):
            status = STATUS_FINISHED
        else:
            status = STATUS_SAILING
        return BoatState(
            time_s=float(s.time_s[0]), x_m=x, y_m=y, heading_deg=float(s.heading_deg[0]),
            speed_ms=float(s.speed_ms[0]), wind_dir_deg=float(s.wind_dir_deg[0]),
            wind_speed_ms=float(s.wind_speed_ms[0]), wind_angle_deg=wind_angle,
            waypoint_index=int(s.waypoint_index[0]),
            waypoint_bearing_deg=float(s.waypoint_bearing_deg[0]),
            waypoint_dist_m=float(s.waypoint_dist_m[0]), rudder_deg=self._rudder,
            sheet_deg=self._sheet, boom_deg=boom_deg(self._sheet, wind_angle),
            latitude_deg=lat, longitude_deg=lon, status=status,
            waypoints=tuple(self.course.sailed_waypoints),
            n_gates=len(self.course.waypoints) if self.course.home else None,
        )

    def _amend(self, s: BoatState) -> BoatState:
        return dataclasses.replace(s, rudder_deg=self._rudder, sheet_deg=self._sheet,
                                   boom_deg=boom_deg(self._sheet, s.wind_angle_deg))

    def _log_row(self) -> None:
        s = self._world.sensors()
        heading = float(s.heading_deg[0])
        desired = float(s.waypoint_bearing_deg[0])
        e = (desired - heading + 180.0) % 360.0 - 180.0
        de = 0.0 if math.isnan(self._prev_e) else e - self._prev_e
        if bool(s.active[0]) or self._rows == 0:
            self._sum_e2 += e * e
            self._sum_xte += abs(float(s.cross_track_m[0]))
            self._rows += 1
        self._prev_e = e
        if self._log is None:
            return
        st = self._snapshot
        values = [float(s.time_s[0]), float(s.x_m[0]), float(s.y_m[0]), heading, desired, e, de,
                  self._rudder, self._sheet, float(s.wind_dir_deg[0]),
                  float(s.wind_speed_ms[0]), int(s.waypoint_index[0]), float(s.speed_ms[0]),
                  float(s.wind_angle_deg[0]), st.boom_deg, float(s.waypoint_dist_m[0]),
                  float(s.cross_track_m[0]), float(s.distance_m[0])]
        self._log.writerow([f"{v:.10g}" for v in values] + [st.status])  # as floats sail
        self._log_file.flush()

    def _finish_run(self, interrupted: bool = False) -> None:
        s = self._world.sensors()
        finished = bool(s.finished[0])
        n = max(self._rows, 1)
        summary = {
            "run": self.run, "seed": self._seed, "course": self.course.name,
            "wind": self.wind.name, "model": self.config.model,
            "status": "interrupted" if interrupted else self._snapshot.status,
            "finished": finished,
            "finish_time_s": round(float(s.time_s[0]), 9) if finished else None,
            "time_s": round(float(s.time_s[0]), 9), "distance_m": float(s.distance_m[0]),
            "bearing_rmse_deg": math.sqrt(self._sum_e2 / n),
            "mean_cross_track_m": self._sum_xte / n,
            "slips": self.slips,
            "log": str(self._log_path) if self._log_path is not None else None,
        }
        self.summaries.append(summary)
        self.reports.put(summary)
        if self._log_file is not None:
            self._log_file.close()
        self._log = None
        self._log_file = None
        self._run_open = False

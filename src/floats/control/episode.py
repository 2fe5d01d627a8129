"""Sailing runs: a rudder controller, the sail trim and the navigator steering a batch of boats.

``simulate(controller, runs)`` sails every run of a batch at once on one :class:`floats.sim.World`.
Each control step (1 Hz by default; any rate whose period is a whole number of simulator ticks):

    desired = Navigator.desired_heading(waypoint bearing, true wind)
    e       = wrap(desired − heading)                     heading error, degrees
    rudder  = controller.step(e)                           held for the next ticks
    sheet   = sail_trim(wind angle to the bow)             same for every controller
    world.step(rudder, sheet) × ticks_per_step

Metrics per run, sampled at every control step from the start until the boat finishes (or the
time limit, a DNF):
    rmse_deg            sqrt(mean e²), the study's metric
    mean_cross_track_m  mean |signed distance from the current leg's line|
    rudder_effort_deg   mean |Δr| per control step (how much the rudder is worked)
    distance_m          distance sailed; finish_time_s (nan for a DNF); n_steps samples

Every quantity is computed per boat with element-wise array operations, so a run's result is
bit-identical whatever batch it sails in (the experiment rig relies on it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np

from floats.errors import FloatsError
from floats.fuzzy import fou_shift, load_system
from floats.sim import World, get_course, get_wind
from floats.sim.courses import Course
from floats.sim.wind import WindConfig

from .navigation import Navigator, heading_error
from .rudder import FuzzyRudder, PIDRudder
from .sail import sail_trim

CONTROLLER_KINDS = ("t1", "it2", "pid", "file")
MODELS = ("tracksail", "dynamic")
TRACE_FIELDS = ("time_s", "x_m", "y_m", "heading_deg", "desired_heading_deg", "e_deg", "de_deg",
                "rudder_deg", "sail_deg", "wind_dir_deg", "wind_speed_ms", "waypoint_index")
DYNAMIC_NO_GO_DEG = 45.0


@lru_cache(maxsize=1)
def default_rudder_system():
    """The shipped type-1 rudder FLC (``floats/control/data/rudder_t1.toml``); see
    docs/controllers.md for its sets and rules."""
    path = resources.files("floats.control") / "data" / "rudder_t1.toml"
    with resources.as_file(path) as p:
        return load_system(p)


def default_rudder_system_path() -> str:
    """Where the shipped T1 rudder system file lives (to copy and edit)."""
    return str(resources.files("floats.control") / "data" / "rudder_t1.toml")


@dataclass(frozen=True)
class ControllerSpec:
    """Which rudder controller: ``t1``, ``it2`` (the T1 system moved by ``fou``), ``pid``, or
    ``file`` (a fuzzy system TOML at ``system_path``, moved by ``fou`` if it is type-1)."""

    kind: str = "t1"
    fou: float = 0.0
    type_reduction: str = "exact"
    system_path: str | None = None

    def __post_init__(self):
        if self.kind not in CONTROLLER_KINDS:
            raise FloatsError(f"controller: unknown kind {self.kind!r} "
                              f"(known: {', '.join(CONTROLLER_KINDS)})")
        fou = float(self.fou)
        if not np.isfinite(fou) or fou < 0:
            raise FloatsError(f"fou: must be a finite number >= 0, got {self.fou!r}")
        object.__setattr__(self, "fou", fou)
        if self.kind == "file" and not self.system_path:
            raise FloatsError("controller: kind 'file' needs a system_path")
        if self.kind in ("t1", "pid") and fou != 0.0:
            raise FloatsError(f"fou: controller {self.kind!r} takes no FOU size (got {fou:g})")

    @property
    def label(self) -> str:
        """Short name: ``t1``, ``it2-fou10``, ``pid``, ``file:NAME``."""
        if self.kind == "it2":
            return f"it2-fou{self.fou:g}"
        if self.kind == "file":
            return f"file:{self.system_path}"
        return self.kind


def fuzzy_system_for(spec: ControllerSpec):
    """The fuzzy system a spec steers with (None for PID)."""
    if spec.kind == "pid":
        return None
    if spec.kind == "file":
        system = load_system(spec.system_path)
        if spec.fou > 0:
            if system.is_type2:
                raise FloatsError(f"fou: {spec.system_path} is already type-2; "
                                  "a FOU size applies to a type-1 system")
            system = fou_shift(system, spec.fou)
        return system
    system = default_rudder_system()
    return fou_shift(system, spec.fou) if spec.kind == "it2" else system


def make_rudder(spec: ControllerSpec, rate_hz: float = 1.0):
    """A fresh rudder controller for a spec (call ``reset(n)`` before use)."""
    if spec.kind == "pid":
        return PIDRudder(period_s=1.0 / rate_hz)
    system = fuzzy_system_for(spec)
    if len(system.inputs) != 2:
        raise FloatsError(f"controller: a rudder system needs two inputs (e, de), "
                          f"got {len(system.inputs)}")
    return FuzzyRudder(system, type_reduction=spec.type_reduction if system.is_type2 else None)


@dataclass(frozen=True)
class RunSetup:
    """One run: a course (name, TOML path or Course), a wind configuration (name or WindConfig)
    and the seed of its wind (int or SeedSequence)."""

    course: str | Course
    wind: str | WindConfig
    seed: int | np.random.SeedSequence = 0


@dataclass(frozen=True)
class RunResult:
    rmse_deg: float
    finished: bool
    finish_time_s: float
    distance_m: float
    mean_cross_track_m: float
    rudder_effort_deg: float
    n_steps: int
    trace: dict | None = field(default=None, compare=False, repr=False)

    @property
    def dnf(self) -> bool:
        return not self.finished

    def metrics(self) -> dict:
        """The scalar metrics as a plain dict (JSON-ready)."""
        return {
            "rmse_deg": self.rmse_deg,
            "finished": self.finished,
            "finish_time_s": None if np.isnan(self.finish_time_s) else self.finish_time_s,
            "distance_m": self.distance_m,
            "mean_cross_track_m": self.mean_cross_track_m,
            "rudder_effort_deg": self.rudder_effort_deg,
            "n_steps": self.n_steps,
        }


def ticks_per_step(rate_hz: float, dt_s: float) -> int:
    """Simulator ticks per control step; the control period must be a whole number of ticks."""
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise FloatsError(f"rate_hz: must be > 0, got {rate_hz!r}")
    if not np.isfinite(dt_s) or dt_s <= 0:
        raise FloatsError(f"dt_s: must be > 0, got {dt_s!r}")
    ratio = 1.0 / (rate_hz * dt_s)
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise FloatsError(f"rate_hz: the control period 1/{rate_hz:g} s is not a whole number "
                          f"of simulator ticks of {dt_s:g} s")
    return int(k)


def _resolve(runs: Sequence[RunSetup]):
    courses = [r.course if isinstance(r.course, Course) else get_course(r.course) for r in runs]
    winds = [r.wind if isinstance(r.wind, WindConfig) else get_wind(r.wind) for r in runs]
    return courses, winds, [r.seed for r in runs]


def simulate(controller: ControllerSpec, runs: Sequence[RunSetup], *, model: str = "tracksail",
             rate_hz: float = 1.0, time_limit_s: float = 600.0, dt_s: float = 0.1,
             keep_trace: bool = False, model_options: dict | None = None) -> list[RunResult]:
    """Sail every run as one batch with the given controller; one RunResult per run, in order."""
    if not isinstance(controller, ControllerSpec):
        raise FloatsError("controller: expected a ControllerSpec")
    if model not in MODELS:
        raise FloatsError(f"model: unknown boat model {model!r} (known: {', '.join(MODELS)})")
    runs = list(runs)
    if not runs:
        return []
    k = ticks_per_step(rate_hz, dt_s)
    courses, winds, seeds = _resolve(runs)
    world = World(courses, winds, seeds, model=model, time_limit_s=time_limit_s, dt_s=dt_s,
                  **(model_options or {}))
    n = len(runs)
    rudder = make_rudder(controller, rate_hz)
    rudder.reset(n)
    nav = Navigator(no_go_deg=DYNAMIC_NO_GO_DEG if model == "dynamic" else 0.0)
    nav.reset(n)

    sum_e2 = np.zeros(n)
    sum_xte = np.zeros(n)
    sum_effort = np.zeros(n)
    n_steps = np.zeros(n, dtype=np.int64)
    rows: list[dict] = []

    s = world.sensors()
    while s.active.any():
        act = s.active
        desired = nav.desired_heading(s.waypoint_bearing_deg, s.wind_dir_deg)
        e = heading_error(desired, s.heading_deg)
        r = rudder.step(e)
        sheet = sail_trim(s.wind_angle_deg)
        sum_e2 += np.where(act, e * e, 0.0)
        sum_xte += np.where(act, np.abs(s.cross_track_m), 0.0)
        sum_effort += np.where(act, np.abs(rudder.last_delta_deg), 0.0)
        n_steps += act
        if keep_trace:
            rows.append({
                "time_s": s.time_s, "x_m": s.x_m, "y_m": s.y_m, "heading_deg": s.heading_deg,
                "desired_heading_deg": desired, "e_deg": e, "de_deg": rudder.last_de_deg,
                "rudder_deg": r, "sail_deg": sheet, "wind_dir_deg": s.wind_dir_deg,
                "wind_speed_ms": s.wind_speed_ms, "waypoint_index": s.waypoint_index,
            })
        world.step(r, sheet, ticks=k)
        s = world.sensors()

    # a finished boat is frozen at its finish, so its clock reads the finish time
    finish_time = np.where(s.finished, s.time_s, np.nan)

    stacked = {f: np.stack([row[f] for row in rows]) for f in TRACE_FIELDS} if rows else {}
    results = []
    for i in range(n):
        trace = None
        if keep_trace:
            m = int(n_steps[i])
            trace = {f: stacked[f][:m, i].copy() for f in TRACE_FIELDS} if rows else None
        cnt = max(int(n_steps[i]), 1)
        results.append(RunResult(
            rmse_deg=float(np.sqrt(sum_e2[i] / cnt)),
            finished=bool(s.finished[i]),
            finish_time_s=float(finish_time[i]),
            distance_m=float(s.distance_m[i]),
            mean_cross_track_m=float(sum_xte[i] / cnt),
            rudder_effort_deg=float(sum_effort[i] / cnt),
            n_steps=int(n_steps[i]),
            trace=trace,
        ))
    return results

"""The control loop of a batch of boats, shared by :class:`SailingEnv` and the vector env.

One *control step* of every boat is exactly the loop of :func:`floats.control.simulate`, in the
same order and with the same floating-point operations, so that a fuzzy controller run as a
policy through the environment sails the trajectory (and gets the RMSE) of ``floats sail``:

    observe:  desired = Navigator.desired_heading(waypoint bearing, wind from)
              e       = wrap(desired − heading)              (the observation's heading error)
              de      = e − e_prev (0 at an episode's first step)
    act:      rudder  = clip(rudder + Δr, −90, 90)           Δr the action
              sheet   = sail_trim(wind angle to the bow)     (or the action's sheet)
              metrics += e², |cross-track|, |Δr|             (e of the observation acted on)
              world.step(rudder, sheet) × ticks_per_step     (stops early once no boat is active)

Everything is an array of shape (n,) and every operation is element-wise, so boat i's numbers
never depend on the other boats (the World promises the same of the simulator).

With exact readings the step and the observations run as numba kernels (``_kernels.py``), the
same operations in the same order; ``use_kernels = False`` runs the numpy code below instead
(the reference the tests compare with). One boat has its own fused path (``_one.py``).

This module imports no gymnasium: it is the numerical core; ``sailing.py`` and ``vector.py``
wrap it in the Gymnasium APIs.
"""

from __future__ import annotations

import numpy as np

from floats.control.episode import (
    MODELS,
    check_no_go,
    check_readings,
    commands_sent,
    default_no_go,
    read_sensors,
    ticks_per_step,
)
from floats.control.navigation import Navigator, heading_error, wrap_180
from floats.control.rudder import RUDDER_LIMIT_DEG
from floats.control.sail import sail_trim
from floats.errors import FloatsError
from floats.sim import World, get_course, get_wind
from floats.sim.courses import Course
from floats.sim.wind import WindConfig

from . import _kernels
from ._world import step_checked_commands

#: Names of the observation's components, in order (see docs/gym.md for units and bounds).
OBS_NAMES = ("heading_error_deg", "heading_error_change_deg", "wind_angle_deg", "speed_ms",
             "waypoint_dist_m", "rudder_deg")
#: Speed and distance have generous finite bounds (observations are clipped to them): no boat of
#: floats' models outruns the wind, and no study course is more than a few hundred metres long.
SPEED_LIMIT_MS = 50.0
DIST_LIMIT_M = 100_000.0
OBS_LOW = np.array([-180.0, -360.0, -180.0, -SPEED_LIMIT_MS, 0.0, -RUDDER_LIMIT_DEG],
                   dtype=np.float32)
OBS_HIGH = np.array([180.0, 360.0, 180.0, SPEED_LIMIT_MS, DIST_LIMIT_M, RUDDER_LIMIT_DEG],
                    dtype=np.float32)
SHEET_MAX_DEG = 90.0
_LOW64 = OBS_LOW.astype(np.float64)
_HIGH64 = OBS_HIGH.astype(np.float64)
#: Keys of the per-episode summary (``info["metrics"]`` at an episode's last step); the same
#: names and meanings as :meth:`floats.control.RunResult.metrics`.
METRIC_KEYS = ("rmse_deg", "finished", "finish_time_s", "distance_m", "mean_cross_track_m",
               "rudder_effort_deg", "n_steps")


def resolve_course(course) -> Course:
    """A Course from a Course, a study course name or a course TOML path."""
    return course if isinstance(course, Course) else get_course(course)


def resolve_wind(wind) -> WindConfig:
    """A WindConfig from a WindConfig or a configuration name (``A``..``I``, ...)."""
    return wind if isinstance(wind, WindConfig) else get_wind(wind)


def check_model(model) -> str:
    if model not in MODELS:
        raise FloatsError(f"model: unknown boat model {model!r} (known: {', '.join(MODELS)})")
    return model


def check_wind_seed(seed, field: str = "wind_seed"):
    """An int >= 0 or a SeedSequence, as the World accepts it."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise FloatsError(f"{field}: expected an int >= 0 or a numpy SeedSequence, got {seed!r}")
    return int(seed)


def draw_wind_seed(rng: np.random.Generator) -> int:
    """A World wind seed drawn from an environment's ``np_random`` (reported in the info as
    ``wind_seed``, so ``floats sail --seed`` can sail the same wind)."""
    return int(rng.integers(0, 2**63 - 1))


class Fleet:
    """n boats on one :class:`floats.sim.World`, each in its own episode, stepped together."""

    #: step (exact readings) and observe with the kernels of envs/_kernels.py; False: the numpy
    #: code they reproduce bit for bit (the tests' reference)
    use_kernels = True

    def __init__(self, *, model: str = "tracksail", rate_hz: float = 1.0, dt_s: float = 0.1,
                 time_limit_s: float = 600.0, model_options: dict | None = None,
                 sail_action: bool = False, max_rudder_change_deg: float = 90.0,
                 finish_bonus: float = 10.0, dnf_penalty: float = 10.0,
                 readings: str = "exact", no_go_deg: float | None = None):
        self.model = check_model(model)
        self.readings = check_readings(readings)
        self.no_go_deg = check_no_go(no_go_deg)
        self.k = ticks_per_step(rate_hz, dt_s)
        self.rate_hz = float(rate_hz)
        self.dt_s = float(dt_s)
        self.time_limit_s = float(time_limit_s)
        self.model_options = dict(model_options or {})
        self.sail_action = bool(sail_action)
        m = float(max_rudder_change_deg)
        if not np.isfinite(m) or m <= 0:
            raise FloatsError(f"max_rudder_change_deg: must be a finite number > 0, got "
                              f"{max_rudder_change_deg!r}")
        self.max_rudder_change_deg = m
        for name, v in (("finish_bonus", finish_bonus), ("dnf_penalty", dnf_penalty)):
            if not np.isfinite(float(v)):
                raise FloatsError(f"{name}: must be a finite number, got {v!r}")
        self.finish_bonus = float(finish_bonus)
        self.dnf_penalty = float(dnf_penalty)
        self.world = None
        self.n = 0

    # -- episodes -------------------------------------------------------------------------
    def new_world(self, courses, winds, seeds, model=None, model_options=None):
        """A World for these boats with this fleet's settings (not installed)."""
        model = self.model if model is None else check_model(model)
        opts = self.model_options if model_options is None else dict(model_options)
        return World(list(courses), list(winds), list(seeds), model=model,
                     time_limit_s=self.time_limit_s, dt_s=self.dt_s, **opts)

    def start(self, courses, winds, seeds, model=None, model_options=None) -> None:
        """Start every boat on a new episode: a fresh World of ``len(seeds)`` boats."""
        model = self.model if model is None else check_model(model)
        self.world = self.new_world(courses, winds, seeds, model, model_options)
        self.episode_model = model
        n = self.n = len(seeds)
        self.courses = list(courses)
        self.winds = list(winds)
        self.seeds = list(seeds)
        self._seeds_cache = None
        self.nav = Navigator(no_go_deg=default_no_go(model, self.no_go_deg))
        self.nav.reset(n)
        self.rudder = np.zeros(n)
        self.prev_e = np.full(n, np.nan)
        self.sum_e2 = np.zeros(n)
        self.sum_xte = np.zeros(n)
        self.sum_effort = np.zeros(n)
        self.n_steps = np.zeros(n, dtype=np.int64)
        self.finish_time = np.full(n, np.nan)
        self.sheet = np.zeros(n)
        self.over = np.zeros(n, dtype=bool)     # episode ended (terminated or truncated)
        self.desired = np.zeros(n)
        self.e = np.zeros(n)
        self.e_true = np.zeros(n)
        self.de = np.zeros(n)
        self.s = self.world.sensors()
        everyone = np.ones(n, dtype=bool)
        self._observe(everyone, everyone)

    def restart(self, idx, courses, winds, seeds) -> None:
        """Start boats ``idx`` (int array) on new episodes; the others carry on untouched.

        The World restarts them in place (``World.reset_boats``: each is then bit for bit the
        boat of a fresh World, its own clock at 0) and the navigator forgets their tack."""
        idx = np.asarray(idx, dtype=np.int64)
        self.world.reset_boats(idx, courses=list(courses), winds=list(winds), seeds=list(seeds))
        for j, i in enumerate(idx):
            self.courses[i], self.winds[i], self.seeds[i] = courses[j], winds[j], seeds[j]
        cache = getattr(self, "_seeds_cache", None)
        if cache is not None and cache.dtype == np.int64 and all(type(x) is int for x in seeds):
            cache[idx] = seeds  # int seeds into the int array: no rebuild
        else:
            self._seeds_cache = None
        mask = np.zeros(self.n, dtype=bool)
        mask[idx] = True
        self.nav.reset(self.n, mask)
        self.rudder[idx] = 0.0
        self.prev_e[idx] = np.nan
        for a in (self.sum_e2, self.sum_xte, self.sum_effort):
            a[idx] = 0.0
        self.n_steps[idx] = 0
        self.finish_time[idx] = np.nan
        self.sheet[idx] = 0.0
        self.over[idx] = False
        self.s = self.world.sensors()
        if self.readings == "exact" and self.use_kernels:
            self._observe_fresh(mask)
        else:
            self._observe(mask, mask)

    def _observe_fresh(self, update) -> None:
        """``_observe(update, update)`` with exact readings, by the step's kernel: the boats in
        ``update`` start an episode (their ``prev_e`` is NaN, so de = 0); the kernel's step
        outcome (reward, ends, finish times) goes to scratch arrays."""
        s = self.s
        n = self.n
        nav = self.nav
        _kernels.observe(update, s.waypoint_bearing_deg, s.wind_dir_deg, s.heading_deg,
                         float(nav.no_go_deg), float(nav.hysteresis_deg), nav._tack,
                         self.desired, self.e, self.e_true, self.de, self.prev_e, s.finished,
                         s.finished, s.active, s.time_s, self.finish_time,
                         np.zeros(n, dtype=bool), self.finish_bonus, self.dnf_penalty,
                         np.empty(n), np.empty(n, dtype=bool), np.empty(n, dtype=bool))

    def _waypoint_xy(self):
        return self.world.current_waypoint_xy() if self.readings == "tracksail" else None

    def _observe(self, update, fresh) -> None:
        """Heading error and its change from the current sensors for the boats in ``update``
        (the others keep theirs); ``fresh`` marks boats whose episode starts now (their de is
        0, as the fuzzy rudder's first de)."""
        s = self.s
        seen = read_sensors(s, self.readings, self._waypoint_xy())
        # element-wise and, for a given boat, idempotent (its tack state settles in one call)
        desired = self.nav.desired_heading(seen.bearing_deg, seen.wind_dir_deg)
        e = heading_error(desired, seen.heading_deg)
        if self.readings == "exact":
            e_true = e
        else:  # the metric: the true heading error on the tack the navigator chose
            e_true = heading_error(self.nav.heading_for(s.waypoint_bearing_deg, s.wind_dir_deg),
                                   s.heading_deg)
        prev = np.where(fresh, np.nan, self.prev_e)
        # exactly FuzzyRudder's de: 0 at the first step, then e − e_prev; a non-finite e keeps
        # the previous one
        ok = np.isfinite(e)
        first = np.isnan(prev)
        e0 = np.where(ok, e, 0.0)
        de = np.where(first, 0.0, e0 - np.where(first, 0.0, prev))
        self.desired = np.where(update, desired, self.desired)
        self.e = np.where(update, e, self.e)
        self.e_true = np.where(update, e_true, self.e_true)
        self.de = np.where(update, np.where(ok, de, 0.0), self.de)
        self.prev_e = np.where(update, np.where(ok, e, prev), self.prev_e)

    # -- one control step -------------------------------------------------------------------
    def step(self, delta, sheet=None, live=None):
        """One control step of the boats in ``live`` (default: every boat whose episode has not
        ended). ``delta`` (n,) rudder changes in degrees, ``sheet`` (n,) sheet angles or None
        for the standard trim. Returns (reward, terminated, truncated), arrays of shape (n,);
        for boats not in ``live`` they are 0 / False and nothing changes."""
        n = self.n
        live = ~self.over if live is None else np.asarray(live, dtype=bool) & ~self.over
        if self.readings == "exact" and self.use_kernels:
            return self._step_exact(delta, sheet, live)
        s = self.s
        m = self.max_rudder_change_deg
        d = np.asarray(delta, dtype=np.float64).reshape(n)
        d = np.where(np.isfinite(d), np.clip(d, -m, m), 0.0)
        d = np.where(live, d, 0.0)
        rudder = np.where(live, np.clip(self.rudder + d, -RUDDER_LIMIT_DEG, RUDDER_LIMIT_DEG),
                          self.rudder)
        if sheet is None:
            sh = sail_trim(read_sensors(s, self.readings, self._waypoint_xy()).wind_angle_deg)
        else:
            sh = np.asarray(sheet, dtype=np.float64).reshape(n)
            sh = np.where(np.isfinite(sh), np.clip(sh, 0.0, SHEET_MAX_DEG), 0.0)
        sh = np.where(live, sh, self.sheet)
        e = self.e_true
        # like simulate(), count only boats the World still sails (a zero time limit makes a
        # boat DNF before its first step)
        act = live & s.active
        self.sum_e2 += np.where(act, e * e, 0.0)
        self.sum_xte += np.where(act, np.abs(s.cross_track_m), 0.0)
        self.sum_effort += np.where(act, np.abs(d), 0.0)
        self.n_steps += act
        self.rudder = rudder
        self.sheet = sh
        world = self.world
        if not live.all():
            # boats outside `live` must not move: the World steps every active boat, so a
            # partial step is only possible when the others are frozen (episode over)
            if (s.active & ~live & ~self.over).any():
                raise FloatsError("step: every boat whose episode is running must act")
        # one call of k ticks is bit-identical to k calls (the World's promise); frozen boats
        # (finished or out of time) ignore their commands
        world.step(*commands_sent(rudder, sh, self.readings), ticks=self.k)
        s_next = world.sensors()
        just = live & s_next.finished & ~s.finished
        # a finished boat's clock stops at its finish time
        self.finish_time = np.where(just, s_next.time_s, self.finish_time)
        self.s = s_next
        self._observe(live, np.zeros(n, dtype=bool))
        terminated = live & s_next.finished
        truncated = live & ~s_next.finished & ~s_next.active
        self.over = self.over | terminated | truncated
        e_next = np.where(np.isfinite(self.e_true), self.e_true, 0.0)
        reward = -(e_next / 180.0) ** 2
        reward = np.where(terminated, self.finish_bonus, reward)
        reward = np.where(truncated, reward - self.dnf_penalty, reward)
        reward = np.where(live, reward, 0.0)
        return reward, terminated, truncated

    def _step_exact(self, delta, sheet, live):
        """``step`` with exact readings: the same numbers from the kernels of envs/_kernels.py
        (one loop over the boats each instead of some forty numpy calls)."""
        n = self.n
        s = self.s
        d = np.ascontiguousarray(np.asarray(delta, dtype=np.float64).reshape(n))
        use_sheet = sheet is not None
        sh = np.ascontiguousarray(np.asarray(sheet, dtype=np.float64).reshape(n)) \
            if use_sheet else d
        if not live.all() and (s.active & ~live & ~self.over).any():
            # boats outside `live` must not move: the World steps every active boat
            raise FloatsError("step: every boat whose episode is running must act")
        _kernels.act(d, sh, use_sheet, live, self.max_rudder_change_deg, RUDDER_LIMIT_DEG,
                     SHEET_MAX_DEG, self.rudder, self.sheet, self.e_true, s.wind_angle_deg,
                     s.cross_track_m, s.active, self.sum_e2, self.sum_xte, self.sum_effort,
                     self.n_steps)
        world = self.world
        step_checked_commands(world, self.rudder, self.sheet, self.k)  # World.step's kernel
        s_next = world.sensors()
        reward = np.empty(n)
        terminated = np.empty(n, dtype=bool)
        truncated = np.empty(n, dtype=bool)
        nav = self.nav
        _kernels.observe(live, s_next.waypoint_bearing_deg, s_next.wind_dir_deg,
                         s_next.heading_deg, float(nav.no_go_deg), float(nav.hysteresis_deg),
                         nav._tack, self.desired, self.e, self.e_true, self.de, self.prev_e,
                         s.finished, s_next.finished, s_next.active, s_next.time_s,
                         self.finish_time, self.over, self.finish_bonus, self.dnf_penalty,
                         reward, terminated, truncated)
        self.s = s_next
        return reward, terminated, truncated

    # -- read-outs ----------------------------------------------------------------------------
    def observations(self) -> np.ndarray:
        """(n, 6) float32 observations (order OBS_NAMES); non-finite values read as 0."""
        if not self.use_kernels:
            return self.observations_numpy()
        s = self.s
        out = np.empty((self.n, 6), dtype=np.float32)
        _kernels.observe_obs(self.e, self.de, s.wind_angle_deg, s.speed_ms, s.waypoint_dist_m,
                             self.rudder, _LOW64, _HIGH64, out)
        return out

    def observations_numpy(self) -> np.ndarray:
        """:meth:`observations` in numpy (the reference the kernel is tested against)."""
        s = self.s
        cols = np.stack([self.e, self.de, wrap_180(s.wind_angle_deg), s.speed_ms,
                         s.waypoint_dist_m, self.rudder], axis=1)
        cols = np.where(np.isfinite(cols), cols, 0.0)
        return np.clip(cols, OBS_LOW, OBS_HIGH).astype(np.float32)

    def info_arrays(self) -> dict:
        """Per-boat info, (n,) arrays: the float64 values behind the observation (``e_deg`` is
        the heading error to the last bit, for controllers that must reproduce ``simulate()``),
        where the boat is, the wind and the commands, and the World seed of its wind."""
        s = self.s
        seeds = self._seed_array()
        return {
            "e_deg": self.e.copy(), "de_deg": self.de.copy(), "true_e_deg": self.e_true.copy(),
            "desired_heading_deg": self.desired.copy(), "heading_deg": s.heading_deg,
            "time_s": s.time_s, "x_m": s.x_m, "y_m": s.y_m,
            "waypoint_index": s.waypoint_index.astype(np.int64),
            "wind_dir_deg": s.wind_dir_deg, "wind_speed_ms": s.wind_speed_ms,
            "rudder_deg": self.rudder.copy(), "sail_deg": self.sheet.copy(),
            "wind_seed": seeds.copy(),
        }

    def _seed_array(self) -> np.ndarray:
        """The boats' World seeds as an (n,) array (int64, or object if one is a SeedSequence),
        built once per start / restart."""
        if getattr(self, "_seeds_cache", None) is None:
            seeds = np.empty(self.n, dtype=object)
            seeds[:] = [repr(x) if isinstance(x, np.random.SeedSequence) else x
                        for x in self.seeds]
            if all(isinstance(x, int) for x in seeds):
                seeds = seeds.astype(np.int64)
            self._seeds_cache = seeds
        return self._seeds_cache

    def metric_arrays(self) -> dict:
        """Per-boat episode metrics so far, (n,) arrays, computed as ``simulate()`` computes
        RunResult (``finish_time_s`` is nan for a boat that has not finished)."""
        cnt = np.maximum(self.n_steps, 1)
        return {
            "rmse_deg": np.sqrt(self.sum_e2 / cnt),
            "finished": self.s.finished.copy(),
            "finish_time_s": self.finish_time.copy(),
            "distance_m": self.s.distance_m.copy(),
            "mean_cross_track_m": self.sum_xte / cnt,
            "rudder_effort_deg": self.sum_effort / cnt,
            "n_steps": self.n_steps.copy(),
        }

    def info(self, i: int) -> dict:
        """Boat i's info as plain Python scalars; once its episode has ended it also holds
        ``metrics`` (see :meth:`metric_arrays`)."""
        s = self.s  # (what info_arrays()[k][i] gives, without building every boat's arrays)
        seeds = self.seeds
        if all(isinstance(x, int) for x in seeds):
            seed = int(seeds[i])
        else:
            x = seeds[i]
            seed = repr(x) if isinstance(x, np.random.SeedSequence) else x
            seed = seed.item() if isinstance(seed, np.generic) else seed
        out = {
            "e_deg": self.e[i].item(), "de_deg": self.de[i].item(),
            "true_e_deg": self.e_true[i].item(), "desired_heading_deg": self.desired[i].item(),
            "heading_deg": s.heading_deg[i].item(), "time_s": s.time_s[i].item(),
            "x_m": s.x_m[i].item(), "y_m": s.y_m[i].item(),
            "waypoint_index": int(s.waypoint_index[i]),
            "wind_dir_deg": s.wind_dir_deg[i].item(), "wind_speed_ms": s.wind_speed_ms[i].item(),
            "rudder_deg": self.rudder[i].item(), "sail_deg": self.sheet[i].item(),
            "wind_seed": seed,
        }
        if self.over[i]:
            out["metrics"] = self.metrics(i)
        return out

    def metrics(self, i: int) -> dict:
        return {k: v[i].item() for k, v in self.metric_arrays().items()}

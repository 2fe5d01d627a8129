"""The world: a batch of boats, each with its own course, wind and seed, stepped together.

``World(courses, winds, seeds, model="tracksail", time_limit_s=600.0, dt_s=0.1, **options)``
holds ``n = len(seeds)`` boats. ``courses`` and ``winds`` are one value for all boats (a name, a
:class:`~floats.sim.courses.Course` / :class:`~floats.sim.wind.WindConfig`, or a TOML path for a
course) or a sequence of ``n``.

Wind: at creation each boat's whole wind series (for the time limit) is drawn from its own
``numpy.random.default_rng(seed)`` (``seed`` an int >= 0 or a ``SeedSequence``), so a boat's wind
depends only on its seed and wind config, never on the batch it runs in.

Stepping: ``step(rudder_deg, sail_deg, ticks=1)`` holds the commands for ``ticks`` ticks of
``dt_s`` and advances every active boat with a numba kernel that loops over boats (each boat's
arithmetic is the same whatever the batch, so a batch of N gives, boat for boat, bit-identical
states to N batches of one; one call with ``ticks=k`` is bit-identical to k calls).

Commands: scalars (for every boat) or ``(n,)`` arrays. The rudder is clipped to [-90, 90] and the
sheet to [0, 90]; **NaN commands are treated as 0** (rudder centred, sail sheeted in) and are
recorded as 0 in the sensors. Commands given to finished / DNF boats are ignored.

Time limit: a boat not finished after ``ceil(time_limit_s / dt_s)`` ticks is flagged DNF. Finished
and DNF boats are frozen: every sensor, including ``time_s``, keeps its last value (so ``time_s``
of a finished boat is its finish time).

Sensors (``sensors()``, a frozen :class:`Sensors` of ``(n,)`` arrays)
    ``time_s``; ``x_m``, ``y_m``; ``heading_deg`` (compass, [0, 360)); ``speed_ms`` (through the
    water along the heading); ``wind_dir_deg`` (true, from) and ``wind_speed_ms`` at the boat's
    current time; ``wind_angle_deg = (wind_dir - heading) mod 360`` (where the wind comes from,
    relative to the bow, clockwise); ``waypoint_index`` (the current waypoint; equals the number
    of waypoints once finished); ``waypoint_bearing_deg`` and ``waypoint_dist_m`` to the current
    waypoint (to the last one once finished); ``cross_track_m``, the signed distance from the
    current leg's line (from the previous waypoint, or the start, to the current waypoint),
    positive when the boat is to the right of the leg's direction (0 for a zero-length leg);
    ``distance_m`` sailed over ground; ``rudder_deg``, ``sail_deg`` (the commands in force);
    ``finished``, ``dnf``, ``active``.

``skip_waypoint(mask)`` moves the masked active boats on to their next waypoint (Tracksail's
``set waypoint``); skipping the last one finishes the run at the boat's current time.

Restarting: ``reset_boats(index, courses=None, winds=None, seeds=None)`` puts the boats at
``index`` (int indices or a boolean mask of shape (n,)) back at their course's start, with a new
course / wind config / seed each (None keeps the boat's current one; one value for all, or one per
restarted boat in ``index`` order). Each restarted boat is then, bit for bit, the boat of a fresh
World made with these arguments and the World's settings: its wind series drawn anew from its
seed, at rest, its own clock at 0, active (DNF at once if the time limit is 0). The other boats
are not touched. Time is kept per boat (an integer tick count each, ``time_s = ticks · dt_s``),
so a restarted boat's ``time_s`` restarts at 0 while the others' run on; ``world.tick`` is the
World's shared count of ticks stepped since it was made and is not reset. Bad arguments raise
FloatsError naming ``index``, ``courses`` / ``course``, ``winds`` / ``wind`` or ``seeds``, and
leave the World unchanged.

``wind_series(i)`` returns boat i's own periods covering the time limit (the same as
``floats.sim.wind_series(winds[i], seeds[i], limit_ticks · dt_s)``, whatever the batch or restart
history).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floats.errors import FloatsError
from floats.sim import dynamic, tracksail
from floats.sim._common import sense, set_commands
from floats.sim.courses import Course, get_course
from floats.sim.wind import WindConfig, get_wind, n_periods, seed_key, wind_table

__all__ = ["World", "Sensors", "MODELS"]

MODELS: tuple[str, ...] = ("tracksail", "dynamic")
_NO_CACHE = np.zeros((1, 1))  # sense's cache rows for a model without them


@dataclass(frozen=True)
class Sensors:
    """Sensor readings of every boat, ``(n,)`` arrays (see the module docstring)."""

    time_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_deg: np.ndarray
    speed_ms: np.ndarray
    wind_dir_deg: np.ndarray
    wind_speed_ms: np.ndarray
    wind_angle_deg: np.ndarray
    waypoint_index: np.ndarray
    waypoint_bearing_deg: np.ndarray
    waypoint_dist_m: np.ndarray
    cross_track_m: np.ndarray
    distance_m: np.ndarray
    rudder_deg: np.ndarray
    sail_deg: np.ndarray
    finished: np.ndarray
    dnf: np.ndarray
    active: np.ndarray


def _per_boat(value, n: int, field: str, single_types: tuple, what: str = "boats (seeds)") -> list:
    if isinstance(value, single_types):
        return [value] * n
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence):
        raise FloatsError(f"{field}: expected one value or a sequence of {n}, got {value!r}")
    if len(value) != n:
        raise FloatsError(f"{field}: got {len(value)} values for {n} {what}")
    return list(value)


def _finite_number(value, field: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FloatsError(f"{field}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise FloatsError(f"{field}: must be finite, got {value!r}")
    return v


def _resolve_courses(course_list: list) -> tuple:
    """Course objects for a per-boat list, each distinct value resolved once."""
    cache: dict = {}  # names and paths (a Course is used as it is: no hashing per boat)
    for c in course_list:
        if isinstance(c, (str, Path)) and c not in cache:
            cache[c] = get_course(c)
    return tuple(
        c if isinstance(c, Course) else cache[c] if isinstance(c, (str, Path)) else get_course(c)
        for c in course_list
    )


def _resolve_winds(wind_list: list) -> tuple:
    """WindConfig objects for a per-boat list, each distinct value resolved once."""
    cache: dict = {}  # names (a WindConfig is used as it is)
    for w in wind_list:
        if isinstance(w, str) and w not in cache:
            cache[w] = get_wind(w)
    return tuple(w if isinstance(w, WindConfig) else cache[w] if isinstance(w, str)
                 else get_wind(w) for w in wind_list)


def _course_rows(c: Course) -> np.ndarray:
    """A course's (4, k) rows: wpx, wpy, legx (start of each leg), legy."""
    pts = np.asarray(c.sailed_waypoints, dtype=float)
    starts = np.vstack([np.asarray(c.start_xy, float)[None, :], pts[:-1]])
    return np.stack([pts[:, 0], pts[:, 1], starts[:, 0], starts[:, 1]])


def _pack_courses(courses: Sequence[Course], min_width: int = 1,
                  cache: dict | None = None) -> tuple:
    """Per-boat waypoint tables ``(wpx, wpy, legx, legy)``, each (n, m) with m the larger of
    ``min_width`` and the most waypoints, padded with each row's last value, plus ``radius``
    and ``n_waypoints`` (n,). Each distinct course is packed once, then rows are gathered;
    ``cache`` (a dict kept by the caller) keeps each course's rows for the next call."""
    n_waypoints = np.array([len(c.sailed_waypoints) for c in courses], dtype=np.int64)
    m = max(int(n_waypoints.max()), int(min_width))
    uniq: dict = {}  # by identity (hashing a Course per boat is slow; equal copies: same rows)
    idx = np.array([uniq.setdefault(id(c), (len(uniq), c))[0] for c in courses],
                   dtype=np.int64)
    table = np.zeros((len(uniq), 4, m))  # wpx, wpy, legx (start of each leg), legy
    for u, c in uniq.values():
        if cache is None:
            rows = _course_rows(c)
        else:
            hit = cache.get(id(c))
            if hit is None or hit[0] is not c:  # (the course is kept: its id stays its own)
                if len(cache) >= 64:  # (courses made anew for each restart: stay bounded)
                    cache.clear()
                hit = cache[id(c)] = (c, _course_rows(c))
            rows = hit[1]
        k = rows.shape[1]
        table[u, :, :k] = rows
        table[u, :, k:] = rows[:, -1:]
    tables = tuple(np.ascontiguousarray(table[idx].transpose(1, 0, 2)))  # (4 rows of (n, m))
    radius = np.array([c.radius_m for c in courses])
    return (*tables, radius, n_waypoints)


def _ticks_per_period(winds: Sequence[WindConfig], dt_s: float) -> np.ndarray:
    """Ticks per wind period per boat (snapped to an integer when within rounding of one)."""
    if len(winds) <= 8:  # (a restart's few boats: the same operations on Python floats)
        out = []
        for w in winds:
            t = w.period_s / dt_s
            r = float(round(t))  # half to even, as np.round
            out.append(r if abs(t - r) < 1e-9 else t)
        return np.array(out)
    tpp = np.array([w.period_s / dt_s for w in winds])
    rounded = np.round(tpp)
    return np.where(np.abs(tpp - rounded) < 1e-9, rounded, tpp)


def _widen(a: np.ndarray, width: int) -> np.ndarray:
    """A (n, m) table widened to (n, width) by repeating each row's last value (``a`` itself if
    it is wide enough)."""
    if a.shape[1] >= width:
        return a
    return np.ascontiguousarray(np.concatenate(
        [a, np.repeat(a[:, -1:], width - a.shape[1], axis=1)], axis=1))


class World:
    """A batch of boats sailing their courses in their winds (see the module docstring)."""

    def __init__(
        self,
        courses,
        winds,
        seeds,
        model: str = "tracksail",
        time_limit_s: float = 600.0,
        dt_s: float = 0.1,
        **model_options,
    ) -> None:
        if isinstance(seeds, (int, np.integer, np.random.SeedSequence, str)):
            raise FloatsError("seeds: expected a sequence of seeds (one per boat)")
        try:
            seeds = list(seeds)
        except TypeError:
            raise FloatsError(f"seeds: expected a sequence of seeds, got {seeds!r}") from None
        n = len(seeds)
        if n < 1:
            raise FloatsError("seeds: needs at least one seed (one boat)")
        keys = [seed_key(s) for s in seeds]
        self.n = n
        self.seeds = tuple(seeds)

        # time
        self.dt_s = _finite_number(dt_s, "dt_s")
        if self.dt_s <= 0:
            raise FloatsError(f"dt_s: must be > 0, got {dt_s!r}")
        self.time_limit_s = _finite_number(time_limit_s, "time_limit_s")
        if self.time_limit_s < 0:
            raise FloatsError(f"time_limit_s: must be >= 0, got {time_limit_s!r}")
        self.limit_ticks = int(math.ceil(self.time_limit_s / self.dt_s - 1e-9))

        # model
        if model not in MODELS:
            raise FloatsError(f"model: unknown model {model!r} (known: {', '.join(MODELS)})")
        self.model = model
        if model == "tracksail":
            self.options = tracksail.tracksail_options(self.dt_s, **model_options)
        else:
            self.options = dynamic.dynamic_options(self.dt_s, **model_options)

        # courses
        self.courses = _resolve_courses(_per_boat(courses, n, "courses", (str, Course, Path)))
        (self._wpx, self._wpy, self._legx, self._legy, self._radius,
         self.n_waypoints) = _pack_courses(self.courses)

        # winds: each boat's series from its own Generator, cached per (seed, config)
        self.winds = _resolve_winds(_per_boat(winds, n, "winds", (str, WindConfig)))
        p = max(n_periods(w, self._duration_s) for w in self.winds)
        self._wdir, self._wspd = wind_table(self.winds, seeds, p, keys)
        self._tpp = _ticks_per_period(self.winds, self.dt_s)
        if model == "tracksail":
            # velocity, wind-index and turn cache of the Tracksail kernel (see advance)
            self._ticks_per_turn = (
                int(round(tracksail.TURN_PERIOD_S / self.dt_s)) if not self.options.smooth else 1)
            self._vcache = np.zeros((n, 16))
            self._vkey = np.full((n, 3), -1.0)
            self._dvx, self._dvy = tracksail.drift_velocity(
                self._wdir, self._wspd, self.options.drift
            )

        # state (the arrays are updated in place; only reset_boats may replace some, and it
        # counts up _version when it runs)
        self._version = 0
        self._rows_cache: dict = {}  # each restart course's packed rows (see _pack_courses)
        self.tick = 0
        self._x = np.empty(n)
        self._y = np.empty(n)
        self._heading = np.empty(n)
        self._speed = np.empty(n)
        self._omega = np.empty(n)
        self._dist = np.empty(n)
        self._ticks = np.empty(n, dtype=np.int64)
        self._wp = np.empty(n, dtype=np.int64)
        self._rudder = np.empty(n)
        self._sail = np.empty(n)
        self._finished = np.empty(n, dtype=bool)
        self._dnf = np.empty(n, dtype=bool)
        self._active = np.empty(n, dtype=bool)
        self._start(np.arange(n))

    @property
    def _duration_s(self) -> float:
        """Simulated time the wind series must cover (the time limit in whole ticks)."""
        return self.limit_ticks * self.dt_s

    def _start(self, idx: np.ndarray) -> None:
        """Put boats ``idx`` at their course's start, at rest, at time 0 (the per-boat state of a
        new World; tables, courses and winds must already be in place)."""
        self._x[idx] = [self.courses[i].start_xy[0] for i in idx]
        self._y[idx] = [self.courses[i].start_xy[1] for i in idx]
        self._heading[idx] = [self.courses[i].start_heading_deg for i in idx]
        for a in (self._speed, self._omega, self._dist, self._ticks, self._wp, self._rudder,
                  self._sail):
            a[idx] = 0
        self._finished[idx] = False
        self._dnf[idx] = self.limit_ticks == 0
        self._active[idx] = self.limit_ticks != 0
        # a Tracksail race (``home``) starts a few metres before gate 0, which Tracksail counts
        # as passed in its first frame: passed at the start here
        for i in idx:
            c = self.courses[i]
            if c.home and self._active[i] and math.hypot(
                    c.start_xy[0] - c.waypoints[0][0],
                    c.start_xy[1] - c.waypoints[0][1]) < c.radius_m:
                self._wp[i] = 1

    # ------------------------------------------------------------------ restarting
    def reset_boats(self, index, courses=None, winds=None, seeds=None) -> None:
        """Restart boats ``index`` at their start, each with a new (or its current) course,
        wind config and seed; the other boats are untouched.

        ``index``: an int (one boat), a sequence / array of distinct boat indices in [0, n), or a
        boolean mask of shape (n,) (boats in ascending order). ``courses``, ``winds``: None (keep
        each boat's), one value for every restarted boat, or a sequence with one value per
        restarted boat (in ``index`` order). ``seeds``: None (keep each boat's, so it sails the
        same wind again) or a sequence of one seed per restarted boat.

        Afterwards each restarted boat is, bit for bit, boat i of a fresh World made with the
        World's settings (model, options, dt, time limit) and these arguments: its wind series is
        drawn anew from its seed, its own clock (``sensors().time_s``) is back at 0, it is active
        (DNF at once if the time limit is 0). ``world.tick`` is the World's shared count of
        stepped ticks and is not reset. Nothing changes if an argument is bad (FloatsError naming
        it)."""
        idx = self._boat_index(index)
        k = idx.size
        what = "restarted boats"
        new_courses = (tuple(self.courses[i] for i in idx) if courses is None else
                       _resolve_courses(_per_boat(courses, k, "courses", (str, Course, Path),
                                                  what)))
        new_winds = (tuple(self.winds[i] for i in idx) if winds is None else
                     _resolve_winds(_per_boat(winds, k, "winds", (str, WindConfig), what)))
        if seeds is None:
            new_seeds = [self.seeds[i] for i in idx]
        else:
            if isinstance(seeds, (int, np.integer, np.random.SeedSequence, str)):
                raise FloatsError("seeds: expected a sequence of seeds (one per restarted boat)")
            try:
                new_seeds = list(seeds)
            except TypeError:
                raise FloatsError(f"seeds: expected a sequence of seeds, got {seeds!r}") from None
            if len(new_seeds) != k:
                raise FloatsError(f"seeds: got {len(new_seeds)} seeds for {k} {what}")
        keys = [seed_key(s) for s in new_seeds]
        if k == 0:
            return

        # everything that can fail first, then the writes (which may replace the tables by
        # wider ones: a new version of the World's arrays)
        self._version += 1
        wpx, wpy, legx, legy, radius, n_wp = _pack_courses(new_courses, self._wpx.shape[1],
                                                           self._rows_cache)
        # wind: the new boats' series over the table's width (the first values of each boat's
        # own stream); a table too short for a new config is widened by repeating each row's
        # last value (values a boat never reaches, see wind_series)
        p = max(self._wdir.shape[1], *(n_periods(w, self._duration_s) for w in new_winds))
        wdir, wspd = wind_table(new_winds, new_seeds, p, keys)
        tpp = _ticks_per_period(new_winds, self.dt_s)

        # waypoint tables: widened (each row padded with its last value, as __init__ pads) if a
        # new course has more waypoints than the table holds
        width = wpx.shape[1]
        for name in ("_wpx", "_wpy", "_legx", "_legy"):
            setattr(self, name, _widen(getattr(self, name), width))
        self._wpx[idx], self._wpy[idx], self._legx[idx], self._legy[idx] = wpx, wpy, legx, legy
        self._radius[idx] = radius
        self.n_waypoints[idx] = n_wp
        self._wdir, self._wspd = _widen(self._wdir, p), _widen(self._wspd, p)
        self._wdir[idx], self._wspd[idx] = wdir, wspd
        self._tpp[idx] = tpp
        if self.model == "tracksail":
            dvx, dvy = tracksail.drift_velocity(wdir, wspd, self.options.drift)
            self._dvx, self._dvy = _widen(self._dvx, p), _widen(self._dvy, p)
            self._dvx[idx], self._dvy[idx] = dvx, dvy
            self._vcache[idx] = 0.0
            self._vkey[idx] = -1.0

        for name, new in (("courses", new_courses), ("winds", new_winds), ("seeds", new_seeds)):
            items = list(getattr(self, name))
            for j, i in enumerate(idx.tolist()):
                items[i] = new[j]
            setattr(self, name, tuple(items))
        self._start(idx)

    def _boat_index(self, index) -> np.ndarray:
        """Distinct boat indices (int64, 1-D) from an int, an index sequence or a bool mask."""
        if isinstance(index, (bool, np.bool_)):
            raise FloatsError("index: expected boat indices or a boolean mask of shape "
                              f"({self.n},), got {index!r}")
        try:
            a = np.asarray(index)
        except (TypeError, ValueError):
            raise FloatsError(f"index: expected boat indices or a mask, got {index!r}") from None
        if a.dtype == np.bool_:
            if a.shape != (self.n,):
                raise FloatsError(f"index: a boolean mask must have shape ({self.n},), "
                                  f"got {a.shape}")
            return np.flatnonzero(a).astype(np.int64)
        if a.size == 0 and a.ndim == 1:
            return np.zeros(0, dtype=np.int64)
        if a.dtype.kind not in "iu" or a.ndim > 1:
            raise FloatsError(f"index: expected integer boat indices (a scalar or 1-D) or a "
                              f"boolean mask, got {index!r}")
        a = a.reshape(-1).astype(np.int64)
        if a.size <= 8:  # (a restart's few boats: Python's ints are quicker than numpy's calls)
            vals = a.tolist()
            lo, hi, distinct = min(vals), max(vals), len(set(vals)) == len(vals)
        else:
            lo, hi = a.min(), a.max()
            distinct = (a[1:] > a[:-1]).all() or np.unique(a).size == a.size
        if lo < 0 or hi >= self.n:
            raise FloatsError(f"index: boat indices must be in [0, {self.n}), got {index!r}")
        if not distinct:
            raise FloatsError(f"index: boat indices must be distinct, got {index!r}")
        return a

    # ------------------------------------------------------------------ stepping
    @property
    def done(self) -> bool:
        """True when no boat is active any more."""
        return not bool(self._active.any())

    @property
    def active(self) -> np.ndarray:
        return self._active.copy()

    def _command(self, value, field: str) -> np.ndarray:
        """A command as a float array of shape (n,) or (1,) (one value for every boat)."""
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise FloatsError(f"{field}: expected numbers, got {value!r}") from None
        if a.ndim == 0:
            return a.reshape(1)
        if a.shape != (self.n,):
            raise FloatsError(f"{field}: expected a scalar or shape ({self.n},), got {a.shape}")
        if not (a.flags.c_contiguous and a.flags.writeable):
            a = a.copy()  # (the kernel's one compiled layout)
        return a

    def step(self, rudder_deg, sail_deg, ticks: int = 1, mask=None) -> None:
        """Hold ``rudder_deg`` / ``sail_deg`` for ``ticks`` ticks and advance the active boats
        (with ``mask``, shape (n,): only the masked ones; the others wait, their clocks
        stopped)."""
        if isinstance(ticks, bool) or not isinstance(ticks, (int, np.integer)) or ticks < 0:
            raise FloatsError(f"ticks: must be an integer >= 0, got {ticks!r}")
        ticks = int(ticks)
        r = self._command(rudder_deg, "rudder_deg")
        s = self._command(sail_deg, "sail_deg")
        if mask is not None:
            m = np.asarray(mask, dtype=bool)
            if m.shape != (self.n,):
                raise FloatsError(f"mask: expected shape ({self.n},), got {m.shape}")
            held = self._active & ~m
            self._active &= m  # the kernels advance (and retire) only these (in place: the
            try:               # World's arrays stay the same objects, see _version)
                self._advance(r, s, ticks)
            finally:
                self._active |= held
            return
        self._advance(r, s, ticks)

    def _advance(self, r: np.ndarray, s: np.ndarray, ticks: int) -> None:
        """The commands into force for the active boats (clipped, NaN as 0), then the model's
        kernel for ``ticks`` ticks."""
        self.tick += ticks
        if not set_commands(r, s, self._active, self._rudder, self._sail) or ticks == 0:
            return
        common = (
            self._x, self._y, self._heading, self._speed,
        )  # fmt: skip
        if self.model == "tracksail":
            o = self.options
            tracksail.advance(
                ticks, *common, self._dist, self._ticks, self._wp, self._active,
                self._finished, self._dnf, self._wpx, self._wpy, self.n_waypoints, self._radius,
                self._wdir, self._wspd, self._dvx, self._dvy, self._tpp, self._rudder,
                self._sail, self.dt_s, self.limit_ticks, float(o.rudder_threads), o.smooth,
                self._ticks_per_turn, self._vcache, self._vkey,
            )  # fmt: skip
        else:
            o = self.options
            dynamic.advance(
                ticks, *common, self._omega, self._dist, self._ticks, self._wp, self._active,
                self._finished, self._dnf, self._wpx, self._wpy, self.n_waypoints, self._radius,
                self._wdir, self._wspd, self._tpp, self._rudder, self._sail,
                self.dt_s, self.limit_ticks, o.rudder_max_deg / 90.0, np.asarray(o.params),
            )  # fmt: skip

    def skip_waypoint(self, mask=True) -> None:
        """Move the masked active boats to their next waypoint; past the last one, finish."""
        m = np.asarray(mask, dtype=bool)
        if m.ndim == 0:
            m = np.full(self.n, bool(m))
        elif m.shape != (self.n,):
            raise FloatsError(f"mask: expected a scalar or shape ({self.n},), got {m.shape}")
        m = m & self._active
        self._wp[m] += 1
        done = m & (self._wp >= self.n_waypoints)
        self._finished[done] = True
        self._active[done] = False

    # ------------------------------------------------------------------ sensing
    def sensors(self) -> Sensors:
        """The current readings of every boat (new arrays, safe to keep)."""
        out = np.empty((6, self.n))
        sense(
            self._x, self._y, self._heading, self._ticks, self._wp, self.n_waypoints,
            self._wpx, self._wpy, self._legx, self._legy, self._wdir, self._wspd, self._tpp,
            self._vcache if self.model == "tracksail" else _NO_CACHE, out,
        )  # fmt: skip
        wdir, wspd, wangle, bearing, dist, xt = out
        return Sensors(
            time_s=self._ticks * self.dt_s,
            x_m=self._x.copy(),
            y_m=self._y.copy(),
            heading_deg=self._heading.copy(),
            speed_ms=self._speed.copy(),
            wind_dir_deg=wdir,
            wind_speed_ms=wspd,
            wind_angle_deg=wangle,
            waypoint_index=self._wp.copy(),
            waypoint_bearing_deg=bearing,
            waypoint_dist_m=dist,
            cross_track_m=xt,
            distance_m=self._dist.copy(),
            rudder_deg=self._rudder.copy(),
            sail_deg=self._sail.copy(),
            finished=self._finished.copy(),
            dnf=self._dnf.copy(),
            active=self._active.copy(),
        )

    def current_waypoint_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """Every boat's current waypoint ``(x_m, y_m)``, (n,) each (the last one once
        finished): the target of ``waypoint_bearing_deg`` and ``waypoint_dist_m``."""
        k = np.minimum(self._wp, self.n_waypoints - 1)
        rows = np.arange(self.n)
        return self._wpx[rows, k].copy(), self._wpy[rows, k].copy()

    def waypoints(self, i: int) -> np.ndarray:
        """Boat ``i``'s waypoints, shape (k, 2) metres."""
        k = int(self.n_waypoints[i])
        return np.stack([self._wpx[i, :k], self._wpy[i, :k]], axis=1)

    def wind_series(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boat ``i``'s precomputed wind: ``(start_s, dir_deg, speed_ms)`` per period, the
        periods covering its time limit (``floats.sim.wind_series(winds[i], seeds[i],
        limit_ticks * dt_s)``, whatever the batch)."""
        p = self.winds[i].period_s
        m = n_periods(self.winds[i], self._duration_s)
        return np.arange(m) * p, self._wdir[i, :m].copy(), self._wspd[i, :m].copy()

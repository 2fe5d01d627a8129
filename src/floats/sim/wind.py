"""Wind models: constant, the study's Gaussian step model (configs A-I), Tracksail's uniform model.

Conventions: the wind direction is the compass direction the wind comes **from** (180 = from the
south, blowing north), in degrees; the speed is in m/s.

Every model is a *step* series: the wind holds a value for ``period_s`` seconds of simulated time,
then changes. Value ``j`` holds for ``t`` in ``[j * period_s, (j + 1) * period_s)``.

Gaussian step model (``kind="gaussian"``, the study's configs A-I)
    For each period a direction ``d`` and a speed ``s`` are drawn independently::

        d ~ N(mu_d, sd_d),  mu_d = (dir_lo + dir_hi) / 2,  sd_d = sd_fraction * (dir_hi - dir_lo)
        s ~ N(mu_s, sd_s),  mu_s = (spd_lo + spd_hi) / 2,  sd_s = sd_fraction * (spd_hi - spd_lo)

    and **kept inside the limits by redrawing** (rejection), i.e. the values follow a Gaussian
    truncated to ``[lo, hi]``; clipping would pile probability mass onto the limits. With the
    default ``sd_fraction = 0.25`` the limits sit at +-2 sd, so about 4.6 % of draws are redrawn
    and the truncated sd is about 0.88 sd. A level whose limits coincide ("none") is the fixed
    value. Direction limits may run past 360 (e.g. 350-370); values are reported mod 360.

Tracksail's uniform model (``kind="uniform"``)
    Tracksail's own wind is uniform and changes every ``CHANGEWIND + 1`` seconds. Our reading: each
    change draws a direction uniformly in ``[dir_lo, dir_hi]`` and a speed uniformly in
    ``[spd_lo, spd_hi]``; ``period_s = changewind_s + 1``. ``get_wind("tracksail")`` uses
    ``changewind_s = 9`` (a change every 10 s) and the study's "high" limits (140-220, 1-13 m/s);
    Tracksail's own constants were not available to us, so build other variants with
    :func:`uniform_wind`.

Constant (``kind="constant"``): one direction and speed for the whole run (:func:`constant_wind`).

Randomness and common random numbers
    A boat's series comes only from ``numpy.random.default_rng(seed)`` (``seed`` an int or a
    ``SeedSequence``; the SeedSequence is never spawned or mutated). Standard normals (or
    uniforms) are drawn in rounds of ``_ROUND`` rows of two columns (column 0 -> direction,
    column 1 -> speed), in the same way for every config, including fixed levels. Hence:

    * the series for a longer run extends the series of a shorter one (prefix-stable);
    * with the default ``sd_fraction`` every Gaussian config accepts the same standard normals
      (``|z| <= 2``), so seed k gives the *same shaped* wind in every config A-I: e.g. configs B
      and D share their speed series, D and H their speed series, and so on.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from floats.errors import FloatsError

__all__ = [
    "WindConfig",
    "WIND_CONFIGS",
    "WIND_LEVELS",
    "get_wind",
    "constant_wind",
    "uniform_wind",
    "wind_series",
    "seed_key",
]

_ROUND = 256  # rows of random numbers drawn per round (fixed: the series is prefix-stable)

#: The study's noise levels: (direction limits from, speed limits m/s).
WIND_LEVELS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "none": ((180.0, 180.0), (7.0, 7.0)),
    "low": ((160.0, 200.0), (4.0, 10.0)),
    "high": ((140.0, 220.0), (1.0, 13.0)),
}

# config -> (speed level, direction level), the study's table (docs/study.md).
_STUDY = {
    "A": ("none", "none"),
    "B": ("low", "none"),
    "C": ("none", "low"),
    "D": ("low", "low"),
    "E": ("high", "none"),
    "F": ("none", "high"),
    "G": ("high", "low"),
    "H": ("low", "high"),
    "I": ("high", "high"),
}

#: The nine study configurations in study order.
WIND_CONFIGS: tuple[str, ...] = tuple(_STUDY)

_KINDS = ("gaussian", "uniform", "constant")


@dataclass(frozen=True)
class WindConfig:
    """A wind model.

    ``dir_limits_deg`` / ``speed_limits_ms`` are ``(lo, hi)``; ``kind`` is ``"gaussian"``,
    ``"uniform"`` or ``"constant"`` (a constant wind uses ``lo``, and needs ``lo == hi``).
    ``sd_fraction`` (Gaussian only) is the sd as a fraction of each range; ``period_s`` the time
    each drawn value holds.
    """

    name: str
    dir_limits_deg: tuple[float, float] = (180.0, 180.0)
    speed_limits_ms: tuple[float, float] = (7.0, 7.0)
    sd_fraction: float = 0.25
    period_s: float = 4.0
    kind: str = "gaussian"

    def __post_init__(self) -> None:
        object.__setattr__(self, "dir_limits_deg", _limits(self.dir_limits_deg, "dir_limits_deg"))
        object.__setattr__(
            self, "speed_limits_ms", _limits(self.speed_limits_ms, "speed_limits_ms")
        )
        if self.speed_limits_ms[0] < 0:
            raise FloatsError("wind.speed_limits_ms: speeds must be >= 0")
        if self.kind not in _KINDS:
            raise FloatsError(f"wind.kind: unknown kind {self.kind!r} (known: {', '.join(_KINDS)})")
        sd = float(self.sd_fraction)
        if not math.isfinite(sd) or sd < 0:
            raise FloatsError(f"wind.sd_fraction: must be a finite number >= 0, got {sd!r}")
        object.__setattr__(self, "sd_fraction", sd)
        p = float(self.period_s)
        if not math.isfinite(p) or p <= 0:
            raise FloatsError(f"wind.period_s: must be a finite number > 0, got {p!r}")
        object.__setattr__(self, "period_s", p)
        if self.kind == "constant" and (
            self.dir_limits_deg[0] != self.dir_limits_deg[1]
            or self.speed_limits_ms[0] != self.speed_limits_ms[1]
        ):
            raise FloatsError("wind.kind: a constant wind needs lo == hi for direction and speed")

    @property
    def mean_dir_deg(self) -> float:
        """Middle of the direction limits (mod 360)."""
        return (0.5 * (self.dir_limits_deg[0] + self.dir_limits_deg[1])) % 360.0

    @property
    def mean_speed_ms(self) -> float:
        """Middle of the speed limits."""
        return 0.5 * (self.speed_limits_ms[0] + self.speed_limits_ms[1])

    @property
    def is_random(self) -> bool:
        """False when the series is the same for every seed."""
        return self.kind != "constant" and (
            self.dir_limits_deg[0] != self.dir_limits_deg[1]
            or self.speed_limits_ms[0] != self.speed_limits_ms[1]
        )


def _limits(value, field: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise FloatsError(f"wind.{field}: expected two numbers (lo, hi), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise FloatsError(f"wind.{field}: limits must be finite, got {value!r}")
    if lo > hi:
        raise FloatsError(f"wind.{field}: lo must be <= hi, got {value!r}")
    return (lo, hi)


def _study_config(name: str, sd_fraction: float = 0.25) -> WindConfig:
    speed_level, dir_level = _STUDY[name]
    return WindConfig(
        name=name,
        dir_limits_deg=WIND_LEVELS[dir_level][0],
        speed_limits_ms=WIND_LEVELS[speed_level][1],
        sd_fraction=sd_fraction,
        period_s=4.0,
        kind="gaussian",
    )


def constant_wind(dir_deg: float = 180.0, speed_ms: float = 7.0, name: str | None = None):
    """A wind that never changes."""
    d, s = float(dir_deg), float(speed_ms)
    return WindConfig(
        name=name or f"constant-{d:g}-{s:g}",
        dir_limits_deg=(d, d),
        speed_limits_ms=(s, s),
        kind="constant",
    )


def uniform_wind(
    dir_limits_deg=(140.0, 220.0),
    speed_limits_ms=(1.0, 13.0),
    changewind_s: float = 9.0,
    name: str | None = None,
) -> WindConfig:
    """Tracksail's uniform model: new uniform draws every ``changewind_s + 1`` seconds."""
    cw = float(changewind_s)
    if not math.isfinite(cw) or cw < 0:
        raise FloatsError(f"wind.changewind_s: must be a finite number >= 0, got {changewind_s!r}")
    return WindConfig(
        name=name or "tracksail",
        dir_limits_deg=tuple(dir_limits_deg),
        speed_limits_ms=tuple(speed_limits_ms),
        period_s=cw + 1.0,
        kind="uniform",
    )


def get_wind(name) -> WindConfig:
    """The wind model called ``name``.

    ``"A"``..``"I"`` (case-insensitive): the study's configs; ``"tracksail"``: Tracksail's uniform
    model (see the module docstring); ``"constant"``: 180 deg at 7 m/s; a :class:`WindConfig` is
    returned as is.
    """
    if isinstance(name, WindConfig):
        return name
    if not isinstance(name, str):
        raise FloatsError(f"wind: expected a wind config name, got {name!r}")
    key = name.strip()
    if key.upper() in _STUDY:
        return _study_config(key.upper())
    if key.lower() == "tracksail":
        return uniform_wind()
    if key.lower() == "constant":
        return constant_wind(name="constant")
    known = ", ".join((*WIND_CONFIGS, "tracksail", "constant"))
    raise FloatsError(f"wind: unknown wind config {name!r} (known: {known})")


def seed_key(seed) -> tuple:
    """A hashable key identifying the random stream of ``seed`` (int or SeedSequence)."""
    if isinstance(seed, np.random.SeedSequence):
        ent = seed.entropy
        ent = tuple(int(e) for e in ent) if isinstance(ent, (list, tuple, np.ndarray)) else ent
        return ("ss", ent, tuple(seed.spawn_key), seed.pool_size)
    if isinstance(seed, (bool, np.bool_)):
        raise FloatsError(f"seeds: expected an int or a SeedSequence, got {seed!r}")
    if isinstance(seed, (int, np.integer)):
        if int(seed) < 0:
            raise FloatsError(f"seeds: seeds must be >= 0, got {seed!r}")
        return ("int", int(seed))
    raise FloatsError(f"seeds: expected an int or a SeedSequence, got {seed!r}")


def n_periods(wind: WindConfig, duration_s: float) -> int:
    """Values needed to cover ``[0, duration_s]`` (one spare)."""
    return int(math.floor(duration_s / wind.period_s + 1e-9)) + 2


def _accepted(rng: np.random.Generator, n: int, z_max: float, uniform: bool) -> np.ndarray:
    """The first ``n`` accepted values of each column of the stream, shape (n, 2)."""
    out = np.empty((n, 2))
    filled = [0, 0]
    while filled[0] < n or filled[1] < n:
        block = rng.random((_ROUND, 2)) if uniform else rng.standard_normal((_ROUND, 2))
        for c in (0, 1):
            if filled[c] >= n:
                continue
            col = block[:, c]
            if not uniform:
                col = col[np.abs(col) <= z_max]
            take = min(n - filled[c], col.size)
            out[filled[c] : filled[c] + take, c] = col[:take]
            filled[c] += take
    return out


# Unit streams already drawn in this process, by (seed_key, stream key): the study's grid sails
# every (course, wind, replicate) seed once per controller (common random numbers), so a worker
# draws each stream once and reuses it (a prefix when a shorter series is asked; drawn again
# when a longer one is). Bounded: the oldest streams are dropped past _UNIT_CACHE_LIMIT bytes.
_UNIT_CACHE: dict[tuple, np.ndarray] = {}
_UNIT_CACHE_LIMIT = 64 << 20
_unit_cache_bytes = 0
_UNIT_CACHE_LOCK = threading.Lock()  # Worlds may be built in several threads (the TCP server)


def _cached_units(seed, key: tuple, n: int) -> np.ndarray:
    """The first ``n`` accepted unit draws of ``seed``'s stream (read-only; key = (seed_key,
    stream key)); the same values as drawing them afresh."""
    global _unit_cache_bytes
    hit = _UNIT_CACHE.get(key)
    if hit is not None and hit.shape[0] >= n:
        return hit[:n]
    units = _accepted(np.random.default_rng(seed), n, key[1][1], key[1][0])
    units.flags.writeable = False
    with _UNIT_CACHE_LOCK:
        old = _UNIT_CACHE.pop(key, None)
        if old is not None:
            _unit_cache_bytes -= old.nbytes
        while _UNIT_CACHE and _unit_cache_bytes + units.nbytes > _UNIT_CACHE_LIMIT:
            _unit_cache_bytes -= _UNIT_CACHE.pop(next(iter(_UNIT_CACHE))).nbytes
        if units.nbytes <= _UNIT_CACHE_LIMIT:
            _UNIT_CACHE[key] = units
            _unit_cache_bytes += units.nbytes
    return units


def _stream_key(wind: WindConfig) -> tuple:
    """What the unit stream depends on besides the seed."""
    uniform = wind.kind == "uniform"
    z_max = math.inf if uniform or wind.sd_fraction == 0 else 0.5 / wind.sd_fraction
    if not uniform and z_max < 1e-3:
        raise FloatsError("wind.sd_fraction: too large (almost every draw would be rejected)")
    return (uniform, z_max)


def _unit_stream(seed, n: int, wind: WindConfig) -> np.ndarray:
    """Standard draws (z for Gaussian, u in [0, 1) for uniform), shape (n, 2)."""
    uniform, z_max = _stream_key(wind)
    return _accepted(np.random.default_rng(seed), n, z_max, uniform)


def _scale(units: np.ndarray, wind: WindConfig) -> tuple[np.ndarray, np.ndarray]:
    """Directions and speeds from unit draws ``units[..., 2]`` (elementwise, exact IEEE ops)."""
    out = []
    for c, (lo, hi) in enumerate((wind.dir_limits_deg, wind.speed_limits_ms)):
        if lo == hi:
            out.append(np.full(units.shape[:-1], lo))
        elif wind.kind == "uniform":
            out.append(lo + (hi - lo) * units[..., c])
        else:
            mid, sd = 0.5 * (lo + hi), wind.sd_fraction * (hi - lo)
            # Guard against rounding at the very edge of the accepted band.
            out.append(np.clip(mid + sd * units[..., c], lo, hi))
    return _wrap360(out[0]), out[1]


def _wrap360(a):
    """Degrees to [0, 360) (``%`` alone gives 360.0 for tiny negative inputs)."""
    r = np.mod(a, 360.0)
    return np.where(r >= 360.0, r - 360.0, r)


def wind_table(winds, seeds, n_values: int, keys=None) -> tuple[np.ndarray, np.ndarray]:
    """Every boat's series at once: ``(dir_deg, speed_ms)`` of shape (n, n_values); row i is
    ``wind_series(winds[i], seeds[i], ...)`` (its first ``n_values`` values). ``keys``: the
    seeds' :func:`seed_key` values if already known."""
    n = len(winds)
    dirs = np.empty((n, n_values))
    speeds = np.empty((n, n_values))
    units: dict = {}
    rows_by_wind: dict = {}
    unit_rows = np.empty((n, n_values, 2))
    if keys is None:
        keys = [seed_key(s) for s in seeds]
    for i, (w, seed, sk) in enumerate(zip(winds, seeds, keys)):
        rows_by_wind.setdefault(id(w), (w, []))[1].append(i)  # by identity: no hash per boat
        if w.is_random:
            key = (sk, _stream_key(w))
            if key not in units:
                units[key] = _cached_units(seed, key, n_values)
            unit_rows[i] = units[key]
    for w, rows in rows_by_wind.values():
        r = np.asarray(rows)
        if w.is_random:
            dirs[r], speeds[r] = _scale(unit_rows[r], w)
        else:
            dirs[r] = _wrap360(w.dir_limits_deg[0])
            speeds[r] = w.speed_limits_ms[0]
    return dirs, speeds


def wind_series(wind, seed, duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One boat's wind: ``(start_s, dir_deg, speed_ms)``, one row per period covering
    ``[0, duration_s]``. Depends only on ``wind`` and ``seed`` (and is prefix-stable in
    ``duration_s``)."""
    wind = get_wind(wind)
    duration_s = float(duration_s)
    if not math.isfinite(duration_s) or duration_s < 0:
        raise FloatsError(f"duration_s: must be a finite number >= 0, got {duration_s!r}")
    n = n_periods(wind, duration_s)
    seed_key(seed)  # validates
    if wind.is_random:
        dirs, speeds = _scale(_unit_stream(seed, n, wind), wind)
    else:
        dirs = np.full(n, _wrap360(wind.dir_limits_deg[0]))
        speeds = np.full(n, wind.speed_limits_ms[0])
    return np.arange(n) * wind.period_s, dirs, speeds

"""Kernels shared by the boat models: wind lookup and the waypoint / finish / time-limit rules.

Per boat ``i`` the world keeps its own tick count ``ticks[i]`` (an integer, never an accumulated
float): the boat's time is ``ticks[i] * dt_s``. Wind value ``j`` of boat ``i`` holds while
``j <= ticks[i] / ticks_per_period[i] < j + 1``.

After each move (``after_move``; the Tracksail kernel applies the same rules inline): if the
boat is within ``radius`` of its current waypoint the waypoint index advances (at most one
waypoint per tick); passing the last one finishes the run. A boat still running when its tick
count reaches ``limit_ticks`` is a DNF. Finished and DNF boats are frozen: no kernel touches
their state again.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def wind_index(tick: int, ticks_per_period: float, n_values: int) -> int:
    j = int((tick + 1e-6) / ticks_per_period)
    if j >= n_values:
        j = n_values - 1
    return j


@njit(cache=True, inline="always")
def next_change_tick(j: int, ticks_per_period: float, n_values: int) -> int:
    """The first tick whose :func:`wind_index` exceeds ``j`` (a huge number past the series)."""
    if j >= n_values - 1:
        return 1 << 62
    t = int(math.ceil((j + 1) * ticks_per_period - 1e-6))
    if t < 0:
        t = 0
    while int((t + 1e-6) / ticks_per_period) <= j:
        t += 1
    while t > 0 and int((t - 1 + 1e-6) / ticks_per_period) > j:
        t -= 1
    return t


@njit(cache=True, inline="always")
def wrap180(a: float) -> float:
    """Wrap degrees to [-180, 180)."""
    return (a + 180.0) % 360.0 - 180.0


@njit(cache=True, inline="always")
def wrap360(a: float) -> float:
    """Wrap degrees to [0, 360) (``%`` alone can return 360.0 for tiny negative inputs)."""
    if 0.0 <= a < 360.0:
        return a
    if -360.0 < a < 0.0:  # what ``%`` computes there (fmod returns a), without the call
        r = a + 360.0
    else:
        r = a % 360.0
    if r >= 360.0:
        r -= 360.0
    return r


@njit(cache=True, inline="always")
def wrap360_near(a: float) -> float:
    """:func:`wrap360` for ``a`` in (-360, 360) (or NaN), with no ``%`` at all (which LLVM
    may otherwise compute, as a call of ``fmod``, ahead of the branch that needs it)."""
    if a < 0.0:
        r = a + 360.0
        if r >= 360.0:
            r -= 360.0
        return r
    return a


@njit(cache=True, inline="always")
def after_move(i, x, y, ticks, wp, active, finished, dnf, wpx, wpy, n_wp, radius, limit_ticks):
    """Waypoint, finish and DNF rules for boat ``i`` after a tick; True if still active."""
    k = wp[i]
    dx = wpx[i, k] - x[i]
    dy = wpy[i, k] - y[i]
    if dx * dx + dy * dy <= radius[i] * radius[i]:
        wp[i] = k + 1
        if k + 1 >= n_wp[i]:
            finished[i] = True
            active[i] = False
            return False
    if ticks[i] >= limit_ticks:
        dnf[i] = True
        active[i] = False
        return False
    return True


@njit(cache=True)
def set_commands(rudder_in, sail_in, active, rudder, sail):
    """The commands in force, in place: ``rudder[i]`` / ``sail[i]`` of every active boat from
    ``rudder_in`` / ``sail_in`` ((n,) or (1,) for all), clipped to [-90, 90] / [0, 90] as
    ``np.clip`` clips (a value equal to a bound is kept, so -0.0 stays -0.0) and NaN read as
    0; True if any boat is active."""
    one_r = rudder_in.shape[0] == 1
    one_s = sail_in.shape[0] == 1
    any_active = False
    for i in range(active.shape[0]):
        if not active[i]:
            continue
        any_active = True
        r = rudder_in[0] if one_r else rudder_in[i]
        if math.isnan(r):
            r = 0.0
        else:
            if r < -90.0:
                r = -90.0
            if r > 90.0:
                r = 90.0
        v = sail_in[0] if one_s else sail_in[i]
        if math.isnan(v):
            v = 0.0
        else:
            if v < 0.0:
                v = 0.0
            if v > 90.0:
                v = 90.0
        rudder[i] = r
        sail[i] = v
    return any_active


@njit(cache=True)
def sense(x, y, heading, ticks, wp, n_wp, wpx, wpy, legx, legy, wdir, wspd, tpp, vcache, out):
    """Per-boat derived readings, into the rows of ``out`` (6, n): ``(wind_dir, wind_speed,
    wind_angle, bearing, dist, cross_track)``, with scalar libm calls so that every boat's
    values are computed the same way whatever the batch.

    ``vcache``: the Tracksail kernel's per-boat cache rows (see ``tracksail.advance``; any
    array narrower than 16 columns for none). Where a row is valid for the boat's tick and the
    wind table's width, the wind's values come from it, and the waypoint's coordinates where
    they are the current waypoint's: the same numbers as the tables hold (copies of them), read
    from one row instead of across the tables (no division, no cache line of the (n, periods)
    wind table per boat)."""
    n = x.shape[0]
    n_val = wdir.shape[1]
    wide = vcache.shape[1] >= 16 and vcache.shape[0] == n
    rad = 180.0 / math.pi
    for i in range(n):
        ti = ticks[i]
        k = wp[i]
        if k > n_wp[i] - 1:
            k = n_wp[i] - 1
        if wide and vcache[i, 6] == ti + 1 and vcache[i, 8] == n_val and ti < vcache[i, 5]:
            wd = vcache[i, 9]
            ws = vcache[i, 10]
        else:
            j = wind_index(ti, tpp[i], n_val)
            wd = wdir[i, j]
            ws = wspd[i, j]
        if wide and vcache[i, 13] == k + 1:
            wx = vcache[i, 14]
            wy = vcache[i, 15]
        else:
            wx = wpx[i, k]
            wy = wpy[i, k]
        xi = x[i]
        yi = y[i]
        out[0, i] = wd
        out[1, i] = ws
        out[2, i] = wrap360(wd - heading[i])
        dx = wx - xi
        dy = wy - yi
        out[3, i] = dx  # the bearing's arguments, until the last loop
        out[4, i] = dy
        lx = legx[i, k]
        ly = legy[i, k]
        ux = wx - lx
        uy = wy - ly
        leg = math.sqrt(ux * ux + uy * uy)
        if leg > 0.0:
            out[5, i] = (uy * (xi - lx) - ux * (yi - ly)) / leg
        else:
            out[5, i] = 0.0
    # the libm calls in a loop of their own (a call in the loop above keeps its other work
    # from overlapping)
    for i in range(n):
        dx = out[3, i]
        dy = out[4, i]
        out[3, i] = wrap360_near(math.atan2(dx, dy) * rad)  # (atan2: within ±180 deg)
        out[4, i] = math.sqrt(dx * dx + dy * dy)

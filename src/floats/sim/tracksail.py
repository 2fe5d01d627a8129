"""The Tracksail boat: kinematics without inertia, faithful to the Tracksail-AI simulator.

State per boat: position ``(x, y)`` in metres (x east, y north) and the compass heading ``h``
(degrees, 0 = north, clockwise). The wind comes from compass direction ``w`` at speed ``V``.
Actuators: rudder ``r`` in [-90, 90] degrees (positive turns clockwise) and the sheet ``s`` in
[0, 90] degrees (the largest angle the boom may swing out from the centreline).

Sail and speed (recomputed every tick, no inertia)
    ``theta = |wrap180(w - h)|`` in [0, 180] is the angle between the bow and where the wind comes
    from. The boom sits at the wind's free (streaming) angle on the leeward side, which is
    ``theta`` off the centreline (measured from the stern), limited by the sheet::

        boom = min(theta, s)
        u = V * |sin(theta - boom)|      # thrust speed along the heading, m/s

    This is Tracksail's ``V * |sin(sail angle in the world - direction the wind blows towards)|``.
    At the best trim ``s = max(0, theta - 90)`` it is ``V sin(theta)`` for ``theta < 90``, ``V``
    beyond and 0 head to wind. A slack sheet (``s >= theta``) lets the sail luff: ``u = 0``.

Leeway drift
    The boat is also carried downwind, towards ``w + 180``, at ``drift * V`` (``drift = 0.05``)::

        dx/dt = u sin(h) + drift V sin(w + 180)
        dy/dt = u cos(h) + drift V cos(w + 180)

    integrated with explicit Euler over the tick ``dt_s`` (0.1 s, Tracksail's tick).

Turning (Tracksail's rudder threads)
    Every 0.5 s of simulated time (every ``round(0.5 / dt_s)``-th tick, counted with integers),
    after that tick's move, the heading changes by ``int(|r| / 10)`` degrees per rudder thread
    towards the rudder side::

        h <- (h + sign(r) * int(|r| / 10) * rudder_threads) mod 360

    Tracksail runs two such threads in a session with one connected controller (a quirk of its
    server), so ``rudder_threads = 2`` by default: up to 18 deg per 0.5 s at |r| = 90. Hence
    |r| < 10 does nothing and an integer heading stays an integer. ``smooth=True`` instead turns
    continuously, every tick, at ``r / 10 * rudder_threads`` degrees per 0.5 s (no integer steps,
    no dead band).

Sensors: ``speed_ms`` is ``u`` of the last tick (0 before the first), the speed through the water
along the heading; the drift is not included (``distance_m`` integrates the speed over ground).

Options (``World(..., model="tracksail", **options)``): ``rudder_threads`` (int >= 1, default 2),
``smooth`` (bool, default False), ``drift`` (leeway fraction >= 0, default 0.05).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from floats.errors import FloatsError
from floats.sim._common import next_change_tick, wind_index, wrap360

__all__ = [
    "TracksailOptions", "tracksail_options", "polar_speed_ms", "drift_velocity", "advance",
]

TURN_PERIOD_S = 0.5


@dataclass(frozen=True)
class TracksailOptions:
    rudder_threads: int = 2
    smooth: bool = False
    drift: float = 0.05


def tracksail_options(dt_s: float, **options) -> TracksailOptions:
    """Validate the model options (FloatsError naming the option)."""
    known = {"rudder_threads", "smooth", "drift"}
    for key in options:
        if key not in known:
            names = ", ".join(sorted(known))
            raise FloatsError(f"model option {key!r}: unknown for 'tracksail' (known: {names})")
    threads = options.get("rudder_threads", 2)
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise FloatsError(f"rudder_threads: must be an integer >= 1, got {threads!r}")
    smooth = options.get("smooth", False)
    if not isinstance(smooth, (bool, np.bool_)):
        raise FloatsError(f"smooth: must be true or false, got {smooth!r}")
    drift = options.get("drift", 0.05)
    try:
        drift = float(drift)
    except (TypeError, ValueError):
        raise FloatsError(f"drift: expected a number, got {drift!r}") from None
    if not math.isfinite(drift) or drift < 0:
        raise FloatsError(f"drift: must be a finite number >= 0, got {drift!r}")
    if not smooth:
        tpt = TURN_PERIOD_S / dt_s
        if abs(tpt - round(tpt)) > 1e-9 or round(tpt) < 1:
            raise FloatsError(
                f"dt_s: the tracksail model turns every 0.5 s, which must be a whole number of "
                f"ticks (got dt_s={dt_s!r}); use smooth=True for other steps"
            )
    return TracksailOptions(int(threads), bool(smooth), drift)


def polar_speed_ms(wind_angle_deg, wind_speed_ms, sheet_deg=None):
    """Thrust speed ``u`` for the angle ``theta`` between bow and wind (any sign, degrees); with
    ``sheet_deg=None`` at the best trim ``max(0, |theta| - 90)``. Array-friendly."""
    theta = np.abs((np.asarray(wind_angle_deg, dtype=float) + 180.0) % 360.0 - 180.0)
    sheet = np.maximum(0.0, theta - 90.0) if sheet_deg is None else np.asarray(sheet_deg, float)
    boom = np.minimum(theta, sheet)
    return np.asarray(wind_speed_ms, float) * np.abs(np.sin(np.radians(theta - boom)))


@njit(cache=True)
def drift_velocity(wdir, wspd, drift):
    """Leeway drift velocity per wind value: ``drift * V * (sin, cos)(w + 180)``, (n, P) each.
    Scalar libm calls (not numpy's SIMD paths) so that every element is computed the same way
    whatever the batch."""
    dvx = np.empty_like(wdir)
    dvy = np.empty_like(wdir)
    deg = math.pi / 180.0
    for i in range(wdir.shape[0]):
        for j in range(wdir.shape[1]):
            to = (wdir[i, j] + 180.0) * deg
            dvx[i, j] = drift * wspd[i, j] * math.sin(to)
            dvy[i, j] = drift * wspd[i, j] * math.cos(to)
    return dvx, dvy


@njit(cache=True, inline="always")
def _sin_deg(a, tab):
    """``math.sin(a * pi / 180)``; for whole degrees in (0, 360] from the table ``tab`` (rows
    of ``(sin, cos, filled)``, filled on first use by the same expression: the same bits)."""
    if 0.0 < a <= 360.0 and tab.shape[0] > 1:
        k = int(a)
        if k == a:
            if tab[k, 2] == 0.0:
                tab[k, 0] = math.sin(a * (math.pi / 180.0))
                tab[k, 1] = math.cos(a * (math.pi / 180.0))
                tab[k, 2] = 1.0
            return tab[k, 0]
    return math.sin(a * (math.pi / 180.0))


@njit(cache=True, inline="always")
def _cos_deg(a, tab):
    """``math.cos(a * pi / 180)``, from the table as :func:`_sin_deg` (call that one first:
    it fills the row)."""
    if 0.0 < a <= 360.0 and tab.shape[0] > 1:
        k = int(a)
        if k == a:
            return tab[k, 1]
    return math.cos(a * (math.pi / 180.0))


@njit(cache=True)
def advance(
    n_ticks, x, y, heading, speed, dist, ticks, wp, active, finished, dnf,
    wpx, wpy, n_wp, radius, wdir, wspd, dvx, dvy, tpp, rudder, sail,
    dt, limit_ticks, threads, smooth, ticks_per_turn, vcache, vkey,
):  # fmt: skip
    """Advance every active boat by up to ``n_ticks`` ticks (in place).

    Per boat the state lives in locals for the call; the velocity only changes when the wind value
    or the heading does, so it is recomputed only then (the same arithmetic either way, so the
    results do not depend on how the ticks are grouped into calls). The ticks go in runs in
    which neither changes and the time limit is not reached (up to the next turn, wind change
    or limit): a run only moves the boat and checks its waypoint, with the velocity times
    ``dt`` taken once per run (the same product every tick took). ``vcache[i]`` keeps
    ``(vx, vy, speed over ground, u)`` between calls, valid for the inputs ``vkey[i]`` =
    ``(wind index, heading, sheet)``; with 16 columns also ``(wind index, its next change
    tick, tick count + 1, ticks to the next turn, number of wind values, the wind's direction,
    speed and drift velocity there)`` at the end of the call, reused when the boat's tick count
    and the wind table's width are unchanged, and ``(waypoint index + 1, its x, y)`` (the
    divisions that find the wind index, and the reads across the boat's rows of the wind and
    waypoint tables, one cache line each, cost more than the ticks; a row of zeros is never
    valid)."""
    n = x.shape[0]
    n_val = wdir.shape[1]
    turn_step = 0.0
    wide = vcache.shape[1] >= 16  # (the World's: see the docstring)
    # sines and cosines of whole degrees (an integer heading stays one, and at the best trim
    # the sail's angle is one), kept per call when it advances enough boats to pay for them
    trig = np.zeros((361 if n >= 32 else 1, 3))
    big = trig.shape[0] > 1
    for i in range(n):
        if not active[i]:
            continue
        r = rudder[i]
        s = sail[i]
        if smooth:
            turn_step = r / 10.0 * threads * (dt / 0.5)
        else:
            steps = math.floor(abs(r) / 10.0) * threads
            turn_step = steps if r > 0 else -steps
        xi = x[i]
        yi = y[i]
        di = dist[i]
        ti = ticks[i]
        h = heading[i]
        k = wp[i]
        if wide and vcache[i, 13] == k + 1:
            wx = vcache[i, 14]
            wy = vcache[i, 15]
        else:
            wx = wpx[i, k]
            wy = wpy[i, k]
        ri = radius[i]
        r2 = ri * ri
        if wide and vcache[i, 6] == ti + 1 and vcache[i, 8] == n_val:
            j = np.int64(vcache[i, 4])
            next_change = np.int64(vcache[i, 5])
            to_turn = np.int64(vcache[i, 7])
            wd = vcache[i, 9]
            ws = vcache[i, 10]
            ex = vcache[i, 11]
            ey = vcache[i, 12]
        else:
            j = wind_index(ti, tpp[i], n_val)
            next_change = next_change_tick(j, tpp[i], n_val)
            to_turn = ticks_per_turn - ti % ticks_per_turn
            wd = wdir[i, j]
            ws = wspd[i, j]
            ex = dvx[i, j]
            ey = dvy[i, j]
        if vkey[i, 0] == j and vkey[i, 1] == h and vkey[i, 2] == s:
            vx = vcache[i, 0]
            vy = vcache[i, 1]
            sp = vcache[i, 2]
            u = vcache[i, 3]
            dirty = False
        else:
            vx = 0.0
            vy = 0.0
            sp = 0.0
            u = speed[i]
            dirty = True
        remaining = n_ticks
        while remaining > 0:
            if ti >= next_change:
                j = wind_index(ti, tpp[i], n_val)
                next_change = next_change_tick(j, tpp[i], n_val)
                wd = wdir[i, j]
                ws = wspd[i, j]
                ex = dvx[i, j]
                ey = dvy[i, j]
                dirty = True
            if dirty:
                theta = abs(wd - h)  # both in [0, 360)
                if theta > 180.0:
                    theta = 360.0 - theta
                boom = theta if theta < s else s
                u = ws * abs(_sin_deg(theta - boom, trig))
                # _sin_deg(h, trig) and _cos_deg(h, trig), the table looked up once
                kh = int(h) if big and 0.0 < h <= 360.0 else -1
                if kh >= 0 and kh == h:
                    if trig[kh, 2] == 0.0:
                        trig[kh, 0] = math.sin(h * (math.pi / 180.0))
                        trig[kh, 1] = math.cos(h * (math.pi / 180.0))
                        trig[kh, 2] = 1.0
                    sin_h = trig[kh, 0]
                    cos_h = trig[kh, 1]
                else:
                    sin_h = math.sin(h * (math.pi / 180.0))
                    cos_h = math.cos(h * (math.pi / 180.0))
                vx = u * sin_h + ex
                vy = u * cos_h + ey
                sp = math.sqrt(vx * vx + vy * vy)
                dirty = False
            # a run of ticks in which neither the wind nor the heading changes and the time
            # limit is not reached, except at its last tick
            seg = remaining
            if smooth:
                seg = 1
            elif to_turn < seg:
                seg = to_turn
            if next_change - ti < seg:
                seg = next_change - ti
            if limit_ticks - ti < seg:
                seg = limit_ticks - ti
            if seg < 1:
                seg = 1
            ax = vx * dt
            ay = vy * dt
            ad = sp * dt
            hit = False
            done = seg
            # a run that cannot reach the waypoint's circle (its length, a metre's thousandth
            # and the sums' rounding to spare) needs no test per tick: the same additions
            dx = wx - xi
            dy = wy - yi
            reach = (seg * (abs(ax) + abs(ay)) + ri + 1e-3
                     + 1e-9 * (abs(xi) + abs(yi) + abs(wx) + abs(wy)))
            if dx * dx + dy * dy > reach * reach:
                for _t in range(seg):
                    xi += ax
                    yi += ay
                    di += ad
            else:
                for t in range(seg):
                    xi += ax
                    yi += ay
                    di += ad
                    dx = wx - xi
                    dy = wy - yi
                    if dx * dx + dy * dy <= r2:
                        hit = True
                        done = t + 1
                        break
            ti += done
            remaining -= done
            if smooth:
                h = wrap360(h + turn_step)
                dirty = True
            else:
                to_turn -= done
                if to_turn == 0:
                    to_turn = ticks_per_turn
                    if turn_step != 0.0:
                        h = wrap360(h + turn_step)
                        dirty = True
            if hit:
                k += 1
                if k >= n_wp[i]:
                    finished[i] = True
                    active[i] = False
                    break
                wx = wpx[i, k]
                wy = wpy[i, k]
            if ti >= limit_ticks:
                dnf[i] = True
                active[i] = False
                break
        if wide:
            vcache[i, 4] = j
            vcache[i, 5] = next_change
            vcache[i, 6] = ti + 1
            vcache[i, 7] = to_turn
            vcache[i, 8] = n_val
            vcache[i, 9] = wd
            vcache[i, 10] = ws
            vcache[i, 11] = ex
            vcache[i, 12] = ey
            vcache[i, 13] = k + 1
            vcache[i, 14] = wx
            vcache[i, 15] = wy
        if not dirty:
            vcache[i, 0] = vx
            vcache[i, 1] = vy
            vcache[i, 2] = sp
            vcache[i, 3] = u
            vkey[i, 0] = j
            vkey[i, 1] = h
            vkey[i, 2] = s
        else:
            vkey[i, 0] = -1.0
        x[i] = xi
        y[i] = yi
        dist[i] = di
        ticks[i] = ti
        heading[i] = h
        speed[i] = u
        wp[i] = k

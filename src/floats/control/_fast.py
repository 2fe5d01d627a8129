"""One control step's arithmetic around the fuzzy engine, per boat in one pass (numba).

``simulate`` spends most of a batch's time outside the engine on ~60 small numpy operations
per control step (readings, navigator, heading error, de, rudder update, sail trim, the
commands sent, the metric sums). For the study's loop (the Tracksail boat's navigator, which
sails straight at the waypoint; a fuzzy rudder with ``de="error"``; exact or Tracksail
readings) these two kernels do the same arithmetic boat by boat, with the same IEEE operations
in the same order as the numpy code in ``episode.py`` / ``rudder.py`` / ``navigation.py`` /
``sail.py``, so the numbers are bit for bit the same (tests/control/test_fast_step.py compares
the two paths).

    pre_engine   readings → desired heading → e_seen, the engine's inputs (e, de), and the
                 rudder's memory of e (``prev_e``, ``last_de``)
    post_engine  Δr → rudder; sheet; the commands sent; the true heading error; metric sums
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _compass_int(a: float) -> float:
    return np.floor(a + 0.5) % 360.0


@njit(cache=True, inline="always")
def _wrap_180(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


@njit(cache=True, inline="always")
def _clip(a: float, lo: float, hi: float) -> float:
    # np.clip: NaN stays NaN
    if a < lo:
        return lo
    if a > hi:
        return hi
    return a


@njit(cache=True)
def pre_engine(heading, bearing, wind_angle, tracksail, prev_e, last_de, x, e_seen, seen_angle,
               ok):
    """Fill ``x`` (n, 2) with the engine's (e, de), ``e_seen`` / ``seen_angle`` (n,) with the
    heading error and wind angle the controller sees, ``ok`` with finite-e flags; update the
    rudder's ``prev_e`` and ``last_de`` in place."""
    n = heading.shape[0]
    for i in range(n):
        if tracksail:
            h = _compass_int(heading[i])
            b = _compass_int(bearing[i])
            wa = _compass_int(wind_angle[i])
        else:
            h = heading[i]
            b = bearing[i]
            wa = wind_angle[i]
        seen_angle[i] = wa
        e = _wrap_180(b % 360.0 - h)
        e_seen[i] = e
        good = math.isfinite(e)
        ok[i] = good
        first = math.isnan(prev_e[i])
        e0 = e if good else 0.0
        if first or not good:
            de = 0.0
        else:
            de = e0 - prev_e[i]
        if good:
            prev_e[i] = e
        last_de[i] = de
        x[i, 0] = e0
        x[i, 1] = de


@njit(cache=True)
def post_engine(delta_in, ok, active, rudder, last_delta, limit, heading, bearing, seen_angle,
                cross_track, e_seen, tracksail, sum_e2, sum_seen2, sum_xte, sum_effort,
                n_steps, r_out, sheet_out, e_out, desired_out):
    """Δr (``delta_in``, 0 for boats not evaluated) → the rudder (in place), the commands sent
    (``r_out``, ``sheet_out``), the true heading error ``e_out`` and desired heading
    ``desired_out``; the metric sums of the active boats (in place)."""
    n = rudder.shape[0]
    for i in range(n):
        d = delta_in[i]
        if not (ok[i] and math.isfinite(d)):
            d = 0.0
        rud = _clip(rudder[i] + d, -limit, limit)
        rudder[i] = rud
        last_delta[i] = d
        a = seen_angle[i]
        if not math.isfinite(a):
            a = 0.0
        a = a % 360.0
        theta = 360.0 - a if a > 180.0 else a
        sheet = _clip(theta - 90.0, 0.0, 90.0)
        desired = bearing[i] % 360.0
        if tracksail:
            e = _wrap_180(desired - heading[i])
            r = np.trunc(_clip(rud, -90.0, 90.0))
            sheet = np.rint(_clip(sheet, 0.0, 90.0))
        else:
            e = e_seen[i]
            r = rud
        r_out[i] = r
        sheet_out[i] = sheet
        e_out[i] = e
        desired_out[i] = desired
        if active[i]:
            sum_e2[i] += e * e
            es = e_seen[i]
            sum_seen2[i] += es * es
            sum_xte[i] += abs(cross_track[i])
            sum_effort[i] += abs(d)
            n_steps[i] += 1


def warm() -> None:
    """Compile (or load from numba's cache) both kernels on a tiny batch."""
    n = 2
    f = [np.zeros(n) for _ in range(14)]
    x = np.zeros((n, 2))
    ok = np.ones(n, dtype=np.bool_)
    steps = np.zeros(n, dtype=np.int64)
    for tracksail in (False, True):
        pre_engine(f[0], f[1], f[2], tracksail, f[3], f[4], x, f[5], f[6], ok)
        post_engine(f[7], ok, ok, f[8], f[9], 90.0, f[0], f[1], f[6], f[2], f[5], tracksail,
                    f[10], f[11], f[12], f[13], steps, f[3], f[4], f[7], f[9])

"""Kernels shared by the boat models: wind lookup and the waypoint / finish / time-limit rules.

Per boat ``i`` the world keeps its own tick count ``ticks[i]`` (an integer, never an accumulated
float): the boat's time is ``ticks[i] * dt_s``. Wind value ``j`` of boat ``i`` holds while
``j <= ticks[i] / ticks_per_period[i] < j + 1``.

After each move (``after_move``): if the boat is within ``radius`` of its current waypoint the
waypoint index advances (at most one waypoint per tick); passing the last one finishes the run.
A boat still running when its tick count reaches ``limit_ticks`` is a DNF. Finished and DNF boats
are frozen: no kernel touches their state again.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def wind_index(tick: int, ticks_per_period: float, n_values: int) -> int:
    j = int((tick + 1e-6) / ticks_per_period)
    if j >= n_values:
        j = n_values - 1
    return j


@njit(cache=True, inline="always")
def wrap180(a: float) -> float:
    """Wrap degrees to [-180, 180)."""
    return (a + 180.0) % 360.0 - 180.0


@njit(cache=True, inline="always")
def wrap360(a: float) -> float:
    """Wrap degrees to [0, 360) (``%`` alone can return 360.0 for tiny negative inputs)."""
    r = a % 360.0
    if r >= 360.0:
        r -= 360.0
    return r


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


def wind_at(ticks: np.ndarray, ticks_per_period: np.ndarray, series: np.ndarray) -> np.ndarray:
    """Vectorised :func:`wind_index` lookup: the current value of each boat's series."""
    j = np.floor((ticks + 1e-6) / ticks_per_period).astype(np.int64)
    np.minimum(j, series.shape[1] - 1, out=j)
    return series[np.arange(series.shape[0]), j]


def wrap360_array(a: np.ndarray) -> np.ndarray:
    """Vectorised :func:`wrap360`."""
    r = np.mod(a, 360.0)
    r[r >= 360.0] -= 360.0
    return r

"""Restart some boats of a running :class:`floats.sim.World` without touching the others.

The vector env keeps every sub-environment's boat in ONE batch World. When one boat's episode
ends and it autoresets, it needs a brand-new boat (its own course, wind series and clock from
tick 0) while the other boats sail on. The World's contract has no such operation, but its
state is entirely per boat: every array attribute whose first axis has length ``n`` belongs to
one boat (position, heading, speed, its own tick count, waypoint tables, wind series, ...), and
two-dimensional tables (waypoints, wind series) are padded to a common width by repeating each
boat's last value. So a restart builds a fresh World for the restarted boats with the same
settings and copies their rows in (widening a table when the new course or wind needs more
columns, padded in the World's own way). The result holds, boat for boat, exactly the state a
World created with these boats would hold, so a restarted boat sails bit for bit as in a new
single-boat World (the vector-env tests check this against single envs across autoresets).

This reads the World's private attributes: if the World grows a public way to replace boats,
use it here instead (the function checks the splice and raises if the layout is not as expected).
"""

from __future__ import annotations

import numpy as np

from floats.errors import FloatsError

_SHARED = ("dt_s", "time_limit_s", "limit_ticks", "model", "options")
_PER_BOAT_TUPLES = ("courses", "winds", "seeds")


def _pad_columns(a: np.ndarray, width: int) -> np.ndarray:
    """Widen a (n, m) table to (n, width) by repeating each row's last value."""
    if a.shape[1] >= width:
        return a
    extra = np.repeat(a[:, -1:], width - a.shape[1], axis=1)
    return np.concatenate([a, extra], axis=1)


def replace_boats(world, idx, fresh) -> None:
    """Replace boats ``idx`` of ``world`` (in place) by the boats of ``fresh`` (a World with
    ``len(idx)`` boats and the same dt, time limit, model and options)."""
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    n, m = world.n, fresh.n
    if idx.size != m:
        raise FloatsError(f"restart: {idx.size} boats to replace but {m} new ones")
    if m == 0:
        return
    if idx.min() < 0 or idx.max() >= n or np.unique(idx).size != idx.size:
        raise FloatsError("restart: boat indices must be distinct and in range")
    for name in _SHARED:
        if getattr(world, name, None) != getattr(fresh, name, None):
            raise FloatsError(f"restart: the new boats' {name} differs from the world's")
    done = set()
    for name, new in vars(fresh).items():
        if not (isinstance(new, np.ndarray) and new.ndim >= 1 and new.shape[0] == m):
            continue
        old = getattr(world, name, None)
        if not (isinstance(old, np.ndarray) and old.ndim == new.ndim and old.shape[0] == n):
            raise FloatsError(f"restart: unexpected World layout ({name})")
        if new.ndim == 2 and new.shape[1] != old.shape[1]:
            width = max(new.shape[1], old.shape[1])
            new = _pad_columns(new, width)
            if old.shape[1] < width:
                old = _pad_columns(old, width)
                setattr(world, name, old)
        elif new.shape[1:] != old.shape[1:]:
            raise FloatsError(f"restart: unexpected World layout ({name})")
        old[idx] = new
        done.add(name)
    for name in _PER_BOAT_TUPLES:
        if hasattr(world, name):
            items = list(getattr(world, name))
            for j, i in enumerate(idx):
                items[i] = getattr(fresh, name)[j]
            setattr(world, name, tuple(items))
    # sanity: the replaced boats now read exactly what the fresh World reads
    a, b = world.sensors(), fresh.sensors()
    for f in ("time_s", "x_m", "y_m", "heading_deg", "wind_dir_deg", "waypoint_bearing_deg"):
        if not np.array_equal(getattr(a, f)[idx], getattr(b, f), equal_nan=True):
            raise FloatsError(f"restart: the World splice failed ({f}); its layout has changed")
    if not {"_ticks", "_x", "_active"} <= done:
        raise FloatsError("restart: unexpected World layout (no per-boat clock)")

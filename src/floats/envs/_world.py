"""The World's own stepping kernel, called without ``World.step``'s per-call checks.

``World.step(rudder, sheet, ticks)`` converts and checks its commands (``np.asarray``, a clip,
a NaN test, ``np.where`` for the boats still sailing) before it calls the boat model's kernel.
The envs' commands are already finite and in range, so they call the kernel directly, with the
World's arguments gathered here exactly as ``World.step`` gathers them: the same kernel on the
same arrays, hence bit for bit the same boats (the tests compare with ``World.step``).
"""

from __future__ import annotations

import numpy as np

from floats.sim import dynamic, tracksail
from floats.sim._common import set_commands


def kernel_and_args(world) -> tuple:
    """``(kernel, args)`` so that ``kernel(ticks, *args)`` is ``World.step``'s kernel call (the
    World's arrays as they are now; kept on the World until ``reset_boats``, the one method
    that may replace them, counts up its ``_version``)."""
    w = world
    kept = getattr(w, "_kernel_args", None)
    if kept is not None and kept[0] == w._version:
        return kept[1], kept[2]
    kernel, args = _gather(w)
    w._kernel_args = (w._version, kernel, args)
    return kernel, args


def _gather(w) -> tuple:
    o = w.options
    common = (w._x, w._y, w._heading, w._speed)
    if w.model == "tracksail":
        return tracksail.advance, (
            *common, w._dist, w._ticks, w._wp, w._active, w._finished, w._dnf, w._wpx, w._wpy,
            w.n_waypoints, w._radius, w._wdir, w._wspd, w._dvx, w._dvy, w._tpp, w._rudder,
            w._sail, w.dt_s, w.limit_ticks, float(o.rudder_threads), o.smooth,
            int(round(tracksail.TURN_PERIOD_S / w.dt_s)) if not o.smooth else 1,
            w._vcache, w._vkey)
    return dynamic.advance, (
        *common, w._omega, w._dist, w._ticks, w._wp, w._active, w._finished, w._dnf, w._wpx,
        w._wpy, w.n_waypoints, w._radius, w._wdir, w._wspd, w._tpp, w._rudder, w._sail,
        w.dt_s, w.limit_ticks, o.rudder_max_deg / 90.0, np.asarray(o.params))


def step_checked_commands(world, rudder, sheet, ticks: int) -> None:
    """``world.step(rudder, sheet, ticks)`` for (n,) float64 commands already finite and within
    [-90, 90] / [0, 90]: commands to finished / DNF boats are ignored, as the World does."""
    world.tick += ticks
    # the World's own setter (its clip and NaN rule change nothing here); False: none active
    if set_commands(rudder, sheet, world._active, world._rudder, world._sail) and ticks:
        kernel, args = kernel_and_args(world)
        kernel(ticks, *args)

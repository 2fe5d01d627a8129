"""The small kernels around the Tracksail kernel: the commands set in place (``set_commands``,
np.clip's bounds and NaN as 0), the bearing's wrap without ``%``, the readings taken from the
kernel's cache row (the same bits as from the tables) and the envs' kernel arguments kept on
the World until ``reset_boats``."""

from __future__ import annotations

import dataclasses

import numpy as np

from floats.envs._world import step_checked_commands
from floats.sim import STUDY_COURSES, WIND_CONFIGS, World
from floats.sim._common import set_commands, wrap360, wrap360_near
from floats.sim.courses import Course
from floats.sim.world import _NO_CACHE

EDGES = np.array([-0.0, 0.0, -90.0, 90.0, -1e-300, 1e-300, np.inf, -np.inf, np.nan, 45.5,
                  -45.5, 95.0, -95.0, 89.99999999999999, -90.00000000000001, 1e308])


def _bits(a):
    return np.asarray(a, dtype=np.float64).view(np.int64)


def test_set_commands_is_clip_then_nan_as_zero():
    n = EDGES.size
    active = np.ones(n, dtype=bool)
    active[3] = False
    rudder = np.full(n, 7.0)
    sail = np.full(n, 7.0)
    assert set_commands(EDGES, EDGES[::-1].copy(), active, rudder, sail)
    for got, cmd, lo in ((rudder, EDGES, -90.0), (sail, EDGES[::-1], 0.0)):
        want = np.clip(cmd, lo, 90.0)
        want[np.isnan(want)] = 0.0
        want[~active] = 7.0  # a frozen boat keeps its command
        assert (_bits(got) == _bits(want)).all()


def test_set_commands_broadcasts_one_value_and_reports_no_active_boat():
    rudder, sail = np.zeros(4), np.zeros(4)
    active = np.array([True, False, True, False])
    assert set_commands(np.array([-120.0]), np.array([np.nan]), active, rudder, sail)
    assert rudder.tolist() == [-90.0, 0.0, -90.0, 0.0] and sail.tolist() == [0.0] * 4
    assert not set_commands(np.array([5.0]), np.array([5.0]), np.zeros(4, bool), rudder, sail)
    assert rudder.tolist() == [-90.0, 0.0, -90.0, 0.0]


def test_world_step_commands_as_before():
    w = World(["single-25"] * EDGES.size, "A", list(range(EDGES.size)))
    w.step(EDGES, EDGES, ticks=0)
    s = w.sensors()
    for got, lo in ((s.rudder_deg, -90.0), (s.sail_deg, 0.0)):
        want = np.clip(EDGES, lo, 90.0)
        want[np.isnan(want)] = 0.0
        assert (_bits(got) == _bits(want)).all()


def test_wrap360_near_is_wrap360_inside_a_turn():
    vals = np.concatenate([
        EDGES[np.abs(EDGES) < 360.0],
        [np.nextafter(-360.0, 0.0), -1e-17, -5e-324, 359.99999999999994, -180.0, 180.0,
         180.00000000000003, -180.00000000000003],
        np.random.default_rng(0).uniform(-360.0, 360.0, 2000)])
    for v in vals:
        a, b = wrap360(v), wrap360_near(v)
        assert (np.isnan(a) and np.isnan(b)) or _bits(a) == _bits(b), v


def _world(n=24):
    courses = [STUDY_COURSES[i % 7] for i in range(n)]
    winds = [WIND_CONFIGS[(2 * i) % 9] for i in range(n)]
    return World(courses, winds, [50 + i for i in range(n)], time_limit_s=90.0)


def _table_sensors(w):
    """The readings with the cache rows ignored (every wind and waypoint read afresh)."""
    kept = w._vcache
    w._vcache = _NO_CACHE
    try:
        return w.sensors()
    finally:
        w._vcache = kept


def _same(a, b):
    for f in dataclasses.fields(a):
        x, y = np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name))
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), f.name


def test_readings_from_the_cache_row_are_the_tables():
    w = _world()
    idx = np.arange(w.n)
    for k in range(120):  # 7 ticks a call: calls end on and next to the wind's changes
        s = w.sensors()
        _same(s, _table_sensors(w))
        rudder = np.where(idx % 2 == 0, 60.0 * np.sin(0.2 * k + idx), 25.0)
        theta = np.abs((s.wind_angle_deg + 180.0) % 360.0 - 180.0)
        w.step(rudder, np.maximum(0.0, theta - 90.0), ticks=7)
        if k == 30:
            w.skip_waypoint(idx % 5 == 0)
        if k == 60:
            w.reset_boats(idx[idx % 4 == 1], courses="double-100", winds="I",
                          seeds=[7] * int((idx % 4 == 1).sum()))
    _same(w.sensors(), _table_sensors(w))


def test_kept_kernel_arguments_follow_a_widening_restart():
    """A restart onto a course with more waypoints widens the World's tables (new arrays):
    the envs' kernel call, its arguments kept on the World, must then use the new ones."""
    a, b = _world(6), _world(6)
    longer = Course("longer", ((0.0, 100.0), (30.0, 200.0), (0.0, 300.0), (0.0, 400.0),
                               (20.0, 500.0), (0.0, 600.0)))
    for k in range(40):
        rudder = np.full(6, 12.0 * np.sin(0.3 * k))
        sheet = np.full(6, 80.0)
        a.step(rudder, sheet, ticks=10)
        step_checked_commands(b, rudder, sheet, 10)
        if k == 10:
            for w in (a, b):
                w.reset_boats([1, 4], courses=longer)
        _same(a.sensors(), b.sensors())
    assert a._wpx.shape[1] >= len(longer.sailed_waypoints)

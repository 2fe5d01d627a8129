"""The world: finishing, DNF, freezing, sensors, skip_waypoint, batch == singles bit for bit."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_helpers import one_boat, wrap180

from floats.errors import FloatsError
from floats.sim import STUDY_COURSES, WIND_CONFIGS, Course, World, constant_wind


def steer(s):
    """A scripted elementwise controller: point at the waypoint, trim the sail."""
    e = wrap180(s.waypoint_bearing_deg - s.heading_deg)
    theta = np.abs(wrap180(s.wind_angle_deg))
    return np.clip(3.0 * e, -90, 90), np.maximum(0.0, theta - 90.0)


def sail(world, ticks_per_control=10, max_steps=10_000, record=False):
    out = []
    for _ in range(max_steps):
        if world.done:
            break
        s = world.sensors()
        if record:
            out.append(s)
        r, sh = steer(s)
        world.step(r, sh, ticks=ticks_per_control)
    return out


def test_straight_run_finishes_and_freezes():
    w = World("single-0", "A", [0])
    sail(w)
    s = w.sensors()
    assert s.finished[0] and not s.dnf[0] and not s.active[0] and w.done
    assert s.waypoint_index[0] == 2
    # running dead downwind at 7 m/s plus 0.35 m/s drift: 485 m in 66.0 s (ticks of 0.1 s)
    assert s.time_s[0] == pytest.approx(math.ceil(485 / 7.35 / 0.1 - 1e-9) * 0.1)
    assert s.y_m[0] >= 485 and s.x_m[0] == pytest.approx(0.0, abs=1e-9)
    assert s.distance_m[0] == pytest.approx(s.y_m[0])
    before = dataclasses.asdict(s)
    w.step(50.0, 10.0, ticks=100)  # frozen: nothing changes, commands ignored
    after = dataclasses.asdict(w.sensors())
    for k in before:
        assert np.array_equal(before[k], after[k]), k


def test_dnf_at_time_limit():
    w = World("single-0", "A", [0, 1], time_limit_s=10.0)
    w.step(0.0, 90.0, ticks=99)
    assert not w.sensors().dnf.any()
    w.step(0.0, 90.0, ticks=50)
    s = w.sensors()
    assert s.dnf.all() and not s.finished.any() and w.done
    assert np.all(s.time_s == 10.0)
    w0 = World("single-0", "A", [0], time_limit_s=0)
    assert w0.done and w0.sensors().dnf[0]


def test_sensors_geometry():
    course = Course("c", [(0, 100), (100, 100)])
    w = World(course, constant_wind(90, 5), [0])
    s = w.sensors()
    assert s.waypoint_index[0] == 0 and s.waypoint_dist_m[0] == 100
    assert s.waypoint_bearing_deg[0] == 0.0 and s.cross_track_m[0] == 0.0
    assert s.wind_angle_deg[0] == 90.0 and s.wind_dir_deg[0] == 90 and s.wind_speed_ms[0] == 5
    w._x[:] = 20.0  # to the right (east) of a northbound leg: positive cross-track
    w._y[:] = 50.0
    s = w.sensors()
    assert s.cross_track_m[0] == pytest.approx(20.0)
    assert s.waypoint_bearing_deg[0] == pytest.approx(360 - math.degrees(math.atan2(20, 50)))
    w.skip_waypoint([True])
    s = w.sensors()
    assert s.waypoint_index[0] == 1
    # second leg runs east from (0, 100): the boat at y = 50 is on its right
    assert s.cross_track_m[0] == pytest.approx(50.0)
    assert s.waypoint_bearing_deg[0] == pytest.approx(math.degrees(math.atan2(80, 50)))
    w.skip_waypoint(True)
    s = w.sensors()
    assert s.finished[0] and s.waypoint_index[0] == 2 and s.time_s[0] == 0.0
    w.skip_waypoint(True)  # finished boats are not touched
    assert w.sensors().waypoint_index[0] == 2


def test_reaches_waypoint_within_radius():
    w = one_boat(heading_deg=0.0, wind_from_deg=180.0, far=False, drift=0.0)
    while not w.done and w.sensors().waypoint_index[0] == 0:
        w.step(0.0, 90.0)
    s = w.sensors()
    assert 235.0 <= s.y_m[0] < 235.0 + 0.7 + 1e-9 and s.finished[0]


def test_heading_and_angles_in_range():
    w = World(list(STUDY_COURSES), list(WIND_CONFIGS[:7]), list(range(7)), model="dynamic")
    for s in sail(w, record=True, max_steps=200):
        for name in ("heading_deg", "wind_angle_deg", "waypoint_bearing_deg", "wind_dir_deg"):
            a = getattr(s, name)
            assert np.all((a >= 0) & (a < 360)), name


def batch_setup(n):
    courses = [STUDY_COURSES[i % 7] for i in range(n)]
    winds = [WIND_CONFIGS[(3 * i) % 9] for i in range(n)]
    seeds = [1000 + i for i in range(n)]
    return courses, winds, seeds


def run_all(world):
    sail(world, ticks_per_control=10)
    return world.sensors()


@pytest.mark.parametrize(
    "model, opts",
    [("tracksail", {}), ("tracksail", {"smooth": True}), ("dynamic", {})],
)
def test_batch_equals_singles_bit_for_bit(model, opts):
    n = 12
    courses, winds, seeds = batch_setup(n)
    batch = run_all(World(courses, winds, seeds, model=model, time_limit_s=300, **opts))
    assert batch.finished.any()
    for i in range(n):
        single = run_all(World(courses[i], winds[i], [seeds[i]], model=model, time_limit_s=300,
                               **opts))
        for f in dataclasses.fields(single):
            a, b = getattr(single, f.name), getattr(batch, f.name)[i : i + 1]
            assert np.array_equal(a, b), (i, f.name)


@pytest.mark.parametrize("model", ["tracksail", "dynamic"])
def test_one_call_of_k_ticks_equals_k_calls(model):
    courses, winds, seeds = batch_setup(5)
    a = World(courses, winds, seeds, model=model)
    b = World(courses, winds, seeds, model=model)
    for _ in range(80):
        r, sh = steer(a.sensors())
        a.step(r, sh, ticks=10)
        for _ in range(10):
            b.step(r, sh)
    sa, sb = a.sensors(), b.sensors()
    for f in dataclasses.fields(sa):
        assert np.array_equal(getattr(sa, f.name), getattr(sb, f.name)), f.name
    assert a.tick == b.tick == 800


def test_same_seed_same_wind_whatever_the_batch():
    w1 = World("single-0", "I", [7])
    w2 = World("single-0", ["A", "I", "I"], [3, 7, np.random.SeedSequence(7)])
    assert np.array_equal(w1.wind_series(0)[1], w2.wind_series(1)[1])
    assert np.array_equal(w1.wind_series(0)[1], w2.wind_series(2)[1])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"courses": "single-9"}, "course"),
        ({"winds": "Q"}, "wind"),
        ({"courses": ["single-0"] * 2}, "courses"),
        ({"winds": ["A"] * 4}, "winds"),
        ({"seeds": []}, "seeds"),
        ({"seeds": 5}, "seeds"),
        ({"seeds": [1, -2, 3]}, "seeds"),
        ({"seeds": [1, 2.5, 3]}, "seeds"),
        ({"time_limit_s": -1}, "time_limit_s"),
        ({"time_limit_s": float("nan")}, "time_limit_s"),
        ({"time_limit_s": float("inf")}, "time_limit_s"),
        ({"dt_s": 0}, "dt_s"),
        ({"model": "catamaran"}, "model"),
        ({"rudder_threads": 0}, "rudder_threads"),
        ({"rudder_threads": 1.5}, "rudder_threads"),
        ({"smooth": "yes"}, "smooth"),
        ({"drift": -0.1}, "drift"),
        ({"keel": 2}, "keel"),
        ({"model": "dynamic", "p9": 0}, "p9"),
        ({"model": "dynamic", "rudder_max_deg": 120}, "rudder_max_deg"),
        ({"model": "dynamic", "smooth": True}, "smooth"),
    ],
)
def test_bad_world_input(kwargs, field):
    args = {"courses": "single-0", "winds": "A", "seeds": [1, 2, 3], **kwargs}
    with pytest.raises(FloatsError, match=field):
        World(**args)


def test_bad_commands():
    w = World("single-0", "A", [1, 2, 3])
    with pytest.raises(FloatsError, match="rudder_deg"):
        w.step(np.zeros(2), 0.0)
    with pytest.raises(FloatsError, match="sail_deg"):
        w.step(0.0, "x")
    with pytest.raises(FloatsError, match="ticks"):
        w.step(0.0, 0.0, ticks=-1)
    with pytest.raises(FloatsError, match="mask"):
        w.skip_waypoint([True])


def test_numpy_arrays_of_names_and_seeds():
    names = np.array(["single-0", "double-25"])
    w = World(names, np.array(["A", "I"]), np.arange(2))
    assert w.courses[1].name == "double-25" and w.winds[1].name == "I"


def test_dynamic_needs_small_dt():
    with pytest.raises(FloatsError, match="dt_s"):
        World("single-0", "A", [0], model="dynamic", dt_s=0.5)


def test_world_wind_rows_match_wind_series():
    from floats.sim import wind_series

    winds = ["A", "I", "tracksail", "D", "I", constant_wind(90, 3)]
    seeds = [5, 5, 5, np.random.SeedSequence(8), 9, 1]
    w = World("single-0", winds, seeds, time_limit_s=300)
    for i, (wind, seed) in enumerate(zip(winds, seeds)):
        _, d, s = wind_series(wind, seed, 300)
        _, wd, ws = w.wind_series(i)
        assert np.array_equal(wd[: d.size], d) and np.array_equal(ws[: s.size], s), i


_SINGLES: dict = {}


@given(order=st.permutations(range(9)), size=st.integers(1, 9))
@settings(max_examples=10, deadline=None)
def test_any_subset_in_any_order_matches_singles(order, size):
    courses, winds, seeds = batch_setup(9)
    pick = list(order[:size])
    batch = run_all(World([courses[i] for i in pick], [winds[i] for i in pick],
                          [seeds[i] for i in pick], time_limit_s=200))
    for row, i in enumerate(pick):
        if i not in _SINGLES:
            _SINGLES[i] = run_all(World(courses[i], winds[i], [seeds[i]], time_limit_s=200))
        for f in dataclasses.fields(batch):
            assert np.array_equal(getattr(batch, f.name)[row], getattr(_SINGLES[i], f.name)[0])

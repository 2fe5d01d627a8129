"""World.reset_boats: a restarted boat is, bit for bit, a fresh World's boat; others untouched."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_helpers import wrap180

from floats.errors import FloatsError
from floats.sim import Course, WindConfig, World, constant_wind

FIELDS = [f.name for f in dataclasses.fields(World("single-0", "A", [0]).sensors())]
# a wind that changes every second: its series is longer than a 4 s config's, so restarting a
# boat into it widens the World's wind table
FAST = WindConfig("fast", (150.0, 210.0), (3.0, 11.0), period_s=1.0)
LONG = Course("long", ((0.0, 100.0), (30.0, 200.0), (0.0, 300.0), (-30.0, 400.0), (0.0, 500.0)),
              radius_m=25.0)


def steer(s):
    """An elementwise controller: boat i's commands depend only on boat i's sensors."""
    e = wrap180(s.waypoint_bearing_deg - s.heading_deg)
    theta = np.abs(wrap180(s.wind_angle_deg))
    return np.clip(3.0 * e, -90, 90), np.maximum(0.0, theta - 90.0)


def run(world, steps, ticks=10):
    """Sail ``steps`` control steps with :func:`steer`; the sensors before each step and after."""
    out = [world.sensors()]
    for _ in range(steps):
        if world.done:
            break
        world.step(*steer(out[-1]), ticks=ticks)
        out.append(world.sensors())
    return out


def row(s, i):
    return {f: getattr(s, f)[i] for f in FIELDS}


def assert_same_boat(batch_trace, i, single_trace):
    """Boat i of a batch trace equals boat 0 of a single-boat trace, step by step, bit for bit
    (the batch may sail on after the single boat is done: then boat i stays frozen)."""
    for k, s in enumerate(batch_trace):
        ref = single_trace[min(k, len(single_trace) - 1)]
        for f in FIELDS:
            a, b = getattr(s, f)[i], getattr(ref, f)[0]
            assert np.array_equal(a, b, equal_nan=True), (k, f, a, b)


def assert_same_wind_and_course(world, i, fresh):
    for a, b in zip(world.wind_series(i), fresh.wind_series(0)):
        assert np.array_equal(a, b)
    assert np.array_equal(world.waypoints(i), fresh.waypoints(0))
    assert world.courses[i] == fresh.courses[0] and world.winds[i] == fresh.winds[0]
    assert world.seeds[i] == fresh.seeds[0]


MODEL_SETUPS = {
    "tracksail": dict(model="tracksail", time_limit_s=150.0),
    "dynamic": dict(model="dynamic", time_limit_s=150.0, dt_s=0.05),
}


@pytest.mark.parametrize("model", sorted(MODEL_SETUPS))
def test_restarted_boats_sail_as_fresh_single_worlds(model):
    kw = MODEL_SETUPS[model]
    w = World(["single-25", "single-0", "single-50", "single-100"], ["A", "D", "I", "B"],
              [0, 1, 2, 3], **kw)
    run(w, 37)
    tick_before = w.tick
    # new courses (one longer than any in the table), new winds (one with a longer series,
    # one the uniform Tracksail model), a SeedSequence seed; given in a non-sorted order
    idx = [3, 1]
    courses = [LONG, "double-25"]
    winds = [FAST, "tracksail"]
    seeds = [np.random.SeedSequence(77), 12]
    w.reset_boats(idx, courses=courses, winds=winds, seeds=seeds)
    assert w.tick == tick_before  # the shared tick count is not reset
    fresh = [World(c, wd, [sd], **kw) for c, wd, sd in zip(courses, winds, seeds)]
    for j, i in enumerate(idx):
        assert_same_wind_and_course(w, i, fresh[j])
        assert w.sensors().time_s[i] == 0.0
    trace = run(w, 400)
    for j, i in enumerate(idx):
        assert_same_boat(trace, i, run(fresh[j], 400))
    assert trace[-1].finished[1]  # the double course was sailed to the end


@pytest.mark.parametrize("model", sorted(MODEL_SETUPS))
def test_other_boats_are_untouched(model):
    kw = MODEL_SETUPS[model]
    args = (["single-25", "double-50", "single-0"], ["I", "G", "A"], [4, 5, 6])
    a, b = World(*args, **kw), World(*args, **kw)
    run(a, 21)
    run(b, 21)
    b.reset_boats(np.array([False, True, False]), courses=LONG, winds=FAST, seeds=[9])
    ta, tb = run(a, 400), run(b, 400)
    for k in range(min(len(ta), len(tb))):
        for i in (0, 2):
            for f in FIELDS:
                assert np.array_equal(getattr(ta[k], f)[i], getattr(tb[k], f)[i],
                                      equal_nan=True), (k, i, f)
    # the untouched boats ended where they end without the restart
    for i in (0, 2):
        assert np.array_equal(row(ta[-1], i)["x_m"], row(tb[-1], i)["x_m"])


def test_defaults_keep_course_wind_and_seed():
    w = World(["single-25", "double-50"], ["I", "H"], [3, np.random.SeedSequence(4)])
    first = run(w, 1000)
    assert w.done
    w.reset_boats(1)  # an int: one boat; course, wind and seed stay
    assert w.courses[1].name == "double-50" and w.winds[1].name == "H"
    again = run(w, 1000)
    for k, s in enumerate(again):
        ref = first[min(k, len(first) - 1)]
        for f in FIELDS:
            assert np.array_equal(getattr(s, f)[1], getattr(ref, f)[1], equal_nan=True), (k, f)
    # boat 0 stayed finished and frozen
    assert again[-1].finished[0] and np.array_equal(row(again[-1], 0)["time_s"],
                                                     row(first[-1], 0)["time_s"])


def test_restart_state_equals_a_fresh_worlds_internals():
    """Every per-boat array (including caches) of a restarted boat holds what a fresh World
    holds for it (2-D tables over the fresh World's width), for both models."""
    for kw in MODEL_SETUPS.values():
        w = World(["single-25", "double-100"], ["I", "C"], [1, 2], **kw)
        run(w, 30)
        w.reset_boats([0], courses=[LONG], winds=[FAST], seeds=[5])
        fresh = World(LONG, FAST, [5], **kw)
        checked = 0
        for name, new in vars(fresh).items():
            if isinstance(new, np.ndarray) and new.ndim >= 1 and new.shape[0] == 1:
                old = getattr(w, name)
                assert old.shape[0] == 2, name
                got = old[0, : new.shape[1]] if new.ndim == 2 else old[0]
                assert np.array_equal(got, new[0], equal_nan=True), name
                checked += 1
        assert checked >= 20


def test_mask_and_indices_agree():
    args = (["single-25", "double-50", "single-0", "single-100"], "G", [1, 2, 3, 4])
    a, b = World(*args), World(*args)
    run(a, 15)
    run(b, 15)
    a.reset_boats(np.array([True, False, True, False]), winds=["I", "E"], seeds=[7, 8])
    b.reset_boats([0, 2], winds=["I", "E"], seeds=[7, 8])
    ta, tb = run(a, 100), run(b, 100)
    for sa, sb in zip(ta, tb):
        for f in FIELDS:
            assert np.array_equal(getattr(sa, f), getattr(sb, f), equal_nan=True)


def test_empty_index_is_a_no_op():
    w = World("single-25", "I", [1, 2])
    run(w, 5)
    before = w.sensors()
    w.reset_boats(np.zeros(2, dtype=bool))
    w.reset_boats([])
    after = w.sensors()
    for f in FIELDS:
        assert np.array_equal(getattr(before, f), getattr(after, f))


def test_zero_time_limit_restarts_as_dnf():
    w = World("single-25", "A", [1, 2], time_limit_s=0)
    w.reset_boats([1], courses=["double-25"])
    s = w.sensors()
    assert s.dnf.all() and not s.active.any() and w.done


@given(data=st.data())
@settings(max_examples=8, deadline=None)
def test_restarts_at_any_time_match_singles(data):
    courses = ["single-0", "single-25", "double-50", "single-100", LONG]
    winds = ["A", "D", "I", "tracksail", FAST, constant_wind(150, 5)]
    n = data.draw(st.integers(1, 4), label="n")
    pick = lambda: (data.draw(st.sampled_from(courses)), data.draw(st.sampled_from(winds)),  # noqa: E731
                    data.draw(st.integers(0, 50)))
    setups = [pick() for _ in range(n)]
    w = World([c for c, _, _ in setups], [x for _, x, _ in setups], [s for _, _, s in setups],
              time_limit_s=120)
    # restart a random subset after a random number of steps, twice; trace[k] = the sensors
    # before control step k (a restart replaces that entry: it happens between two steps)
    starts = {}
    trace = [w.sensors()]
    for _ in range(2):
        trace += run(w, data.draw(st.integers(0, 60), label="steps"))[1:]
        mask = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)))
        new = [pick() for _ in range(int(mask.sum()))]
        w.reset_boats(mask, courses=[c for c, _, _ in new], winds=[x for _, x, _ in new],
                      seeds=[s for _, _, s in new])
        for j, i in enumerate(np.flatnonzero(mask)):
            starts[i] = (len(trace) - 1, new[j])
        trace[-1] = w.sensors()
    trace += run(w, 200)[1:]
    for i, (k0, (c, x, s)) in starts.items():
        assert_same_boat(trace[k0:], i, run(World(c, x, [s], time_limit_s=120), 200))


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda w: w.reset_boats(3), "index"),
        (lambda w: w.reset_boats([-1]), "index"),
        (lambda w: w.reset_boats([0, 0]), "index"),
        (lambda w: w.reset_boats([0.5]), "index"),
        (lambda w: w.reset_boats(True), "index"),
        (lambda w: w.reset_boats(np.array([True, False])), "index"),
        (lambda w: w.reset_boats([[0, 1]]), "index"),
        (lambda w: w.reset_boats("0"), "index"),
        (lambda w: w.reset_boats([0, 1], courses=["single-0"]), "courses"),
        (lambda w: w.reset_boats([0], courses=["nowhere"]), "course"),
        (lambda w: w.reset_boats([0], courses=42), "courses"),
        (lambda w: w.reset_boats([0], winds=["Z"]), "wind"),
        (lambda w: w.reset_boats([0, 2], winds=["A"]), "winds"),
        (lambda w: w.reset_boats([0], seeds=5), "seeds"),
        (lambda w: w.reset_boats([0], seeds=[-5]), "seeds"),
        (lambda w: w.reset_boats([0], seeds=["x"]), "seeds"),
        (lambda w: w.reset_boats([0, 1], seeds=[1]), "seeds"),
        (lambda w: w.reset_boats([0], seeds=7.5), "seeds"),
        (lambda w: w.reset_boats([0], courses=["double-25"], winds=["A"], seeds=[True]),
         "seeds"),
    ],
)
def test_bad_arguments_are_rejected_and_change_nothing(call, field):
    w = World(["single-25", "single-0", "double-50"], "I", [1, 2, 3])
    run(w, 5)
    before = w.sensors()
    tables = (w._wpx.shape, w._wdir.shape)
    with pytest.raises(FloatsError, match=rf"^{field}\b"):
        call(w)
    after = w.sensors()
    for f in FIELDS:
        assert np.array_equal(getattr(before, f), getattr(after, f))
    assert (w._wpx.shape, w._wdir.shape) == tables
    assert w.seeds == (1, 2, 3) and [c.name for c in w.courses] == ["single-25", "single-0",
                                                                   "double-50"]

"""Sail trim, navigation and the rudder controllers' own arithmetic (no simulator needed)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from floats.control import (
    ControllerSpec,
    FuzzyRudder,
    Navigator,
    PIDRudder,
    default_rudder_system,
    heading_error,
    make_rudder,
    sail_trim,
    ticks_per_step,
)
from floats.errors import FloatsError


def test_heading_error_wraps_and_signs():
    assert heading_error(10, 350) == pytest.approx(20)
    assert heading_error(350, 10) == pytest.approx(-20)
    assert heading_error(180, 0) == pytest.approx(-180)  # [-180, 180)
    assert heading_error(0, 0) == 0


@given(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4))
def test_heading_error_range(d, h):
    e = float(heading_error(d, h))
    assert -180 <= e < 180


def test_sail_trim_is_tracksail_best_trim():
    angles = np.array([0, 45, 90, 135, 180, 225, 270, 315, 359])
    np.testing.assert_allclose(sail_trim(angles), [0, 0, 0, 45, 90, 45, 0, 0, 0])
    assert sail_trim(np.array([np.nan, np.inf]))[0] == 0


def test_navigator_plain_bearing_without_no_go_zone():
    nav = Navigator()
    nav.reset(2)
    np.testing.assert_allclose(nav.desired_heading(np.array([10.0, 370.0]), np.array([0, 0])),
                               [10.0, 10.0])


def test_navigator_tacks_with_hysteresis():
    nav = Navigator(no_go_deg=45, hysteresis_deg=10)
    nav.reset(1)
    wind = np.array([0.0])  # wind from the north, waypoint dead upwind
    first = nav.desired_heading(np.array([2.0]), wind)[0]
    assert first == pytest.approx(45.0)  # nearer tack: clockwise of the wind
    # bearing crosses the wind axis a little: keep the tack (hysteresis)
    assert nav.desired_heading(np.array([355.0]), wind)[0] == pytest.approx(45.0)
    # crosses by more than the hysteresis: switch
    assert nav.desired_heading(np.array([340.0]), wind)[0] == pytest.approx(315.0)
    # out of the no-go zone: sail the bearing
    assert nav.desired_heading(np.array([90.0]), wind)[0] == pytest.approx(90.0)


def test_ticks_per_step():
    assert ticks_per_step(1.0, 0.1) == 10
    assert ticks_per_step(2.0, 0.1) == 5
    assert ticks_per_step(10.0, 0.1) == 1
    with pytest.raises(FloatsError, match="rate_hz"):
        ticks_per_step(3.0, 0.1)
    with pytest.raises(FloatsError, match="rate_hz"):
        ticks_per_step(0.0, 0.1)


def test_controller_spec_validation():
    with pytest.raises(FloatsError, match="fou"):
        ControllerSpec("it2", fou=-1)
    with pytest.raises(FloatsError, match="fou"):
        ControllerSpec("t1", fou=5)
    with pytest.raises(FloatsError, match="controller"):
        ControllerSpec("fuzzy")
    assert ControllerSpec("it2", fou=10).label == "it2-fou10"


def test_fuzzy_rudder_is_running_sum_clamped():
    ctl = FuzzyRudder(default_rudder_system())
    ctl.reset(1)
    r = [ctl.step(np.array([170.0]))[0] for _ in range(40)]
    assert r[-1] == pytest.approx(90.0)  # saturates, never beyond
    assert np.all(np.diff(r) >= 0)
    ctl.reset(1)
    assert ctl.step(np.array([0.0]))[0] == pytest.approx(0.0, abs=1e-9)


def test_rudder_sign_turns_towards_error():
    for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=10), ControllerSpec("pid")):
        ctl = make_rudder(spec)
        ctl.reset(2)
        r = ctl.step(np.array([30.0, -30.0]))
        assert r[0] > 0 > r[1], spec


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 45.0, -120.0, 179.0]),
                min_size=1, max_size=12))
def test_non_finite_errors_keep_rudder_finite(seq):
    for spec in (ControllerSpec("t1"), ControllerSpec("it2", fou=20), ControllerSpec("pid")):
        ctl = make_rudder(spec)
        ctl.reset(1)
        for e in seq:
            r = ctl.step(np.array([e]))
            assert np.isfinite(r).all() and abs(r[0]) <= 90


def test_nan_holds_the_rudder():
    ctl = PIDRudder()
    ctl.reset(1)
    r1 = ctl.step(np.array([20.0]))[0]
    assert ctl.step(np.array([np.nan]))[0] == r1


# -- masked resets: restart some boats of a batch, keep the others' state -----------------------

def _controllers():
    return [("navigator", None), ("t1", ControllerSpec("t1")),
            ("it2", ControllerSpec("it2", fou=15)), ("pid", ControllerSpec("pid"))]


def _make(spec):
    return Navigator(no_go_deg=45, hysteresis_deg=10) if spec is None else make_rudder(spec)


def _drive(ctl, n, k, rng):
    """k steps of random headings / errors; returns the last outputs."""
    out = None
    for _ in range(k):
        x = rng.uniform(-180, 180, n)
        if isinstance(ctl, Navigator):
            out = ctl.desired_heading(x % 360.0, np.zeros(n))
        else:
            out = ctl.step(x)
    return out


@pytest.mark.parametrize(("name", "spec"), _controllers())
def test_masked_reset_restarts_only_the_masked_boats(name, spec):
    """After reset(n, mask), a masked boat behaves bit for bit like a controller freshly reset
    for it alone, and an unmasked one like a controller that was never reset."""
    n = 4
    mask = np.array([True, False, True, False])
    batch, never = _make(spec), _make(spec)
    batch.reset(n)
    never.reset(n)
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    _drive(batch, n, 7, rng_a)
    _drive(never, n, 7, rng_b)
    batch.reset(n, mask)
    fresh = [_make(spec) for _ in range(n)]
    for f in fresh:
        f.reset(1)
    rng = np.random.default_rng(2)
    for _ in range(6):
        bearing = rng.uniform(0, 360, n)
        if isinstance(batch, Navigator):
            got = batch.desired_heading(bearing, np.zeros(n))
            ref_never = never.desired_heading(bearing, np.zeros(n))
            ref_fresh = [f.desired_heading(bearing[i:i + 1], np.zeros(1))[0]
                         for i, f in enumerate(fresh)]
        else:
            e = bearing - 180.0
            got = batch.step(e)
            ref_never = never.step(e)
            ref_fresh = [f.step(e[i:i + 1])[0] for i, f in enumerate(fresh)]
        for i in range(n):
            want = ref_fresh[i] if mask[i] else ref_never[i]
            assert got[i] == want, (name, i)


def test_masked_reset_clears_each_state_array():
    ctl = PIDRudder()
    ctl.reset(3)
    for e in (30.0, -10.0, 50.0):
        ctl.step(np.full(3, e))
    ctl.reset(3, np.array([False, True, False]))
    assert ctl.rudder_deg[1] == 0 and np.isnan(ctl.prev_e_deg[1]) and ctl.integral[1] == 0
    assert ctl.last_de_deg[1] == 0 and ctl.last_delta_deg[1] == 0
    assert ctl.integral[0] != 0 and np.isfinite(ctl.prev_e_deg[2]) and ctl.rudder_deg[0] != 0
    fz = FuzzyRudder(default_rudder_system())
    fz.reset(2)
    fz.step(np.array([40.0, 40.0]))
    fz.step(np.array([20.0, 20.0]))
    fz.reset(2, [True, False])
    assert fz.rudder_deg[0] == 0 and np.isnan(fz.prev_e_deg[0]) and fz.last_delta_deg[0] == 0
    assert fz.rudder_deg[1] != 0 and fz.prev_e_deg[1] == 20.0
    nav = Navigator(no_go_deg=45)
    nav.reset(2)
    nav.desired_heading(np.array([2.0, 358.0]), np.zeros(2))  # both enter the zone and tack
    nav.reset(2, np.array([False, True]))
    # boat 0 keeps its tack (hysteresis), boat 1 takes the nearer one afresh
    np.testing.assert_array_equal(nav.desired_heading(np.array([355.0, 2.0]), np.zeros(2)),
                                  [45.0, 45.0])


@pytest.mark.parametrize(("name", "spec"), _controllers())
@pytest.mark.parametrize(
    ("args", "field"),
    [((3, np.array([True, False, True])), "n"),     # batch of 2: a masked reset keeps n
     ((2, np.array([1, 0])), "mask"),               # not boolean
     ((2, np.array([True])), "mask"),               # wrong shape
     ((2, True), "mask"),
     ((-1,), "n"), ((2.5,), "n"), ((True,), "n")],
)
def test_bad_reset_arguments(name, spec, args, field):
    ctl = _make(spec)
    ctl.reset(2)
    with pytest.raises(FloatsError, match=rf"^{field}:"):
        ctl.reset(*args)


def test_full_reset_may_change_the_batch_size():
    for _, spec in _controllers():
        ctl = _make(spec)
        ctl.reset(2)
        ctl.reset(5)
        ctl.reset(5, np.zeros(5, dtype=bool))  # a no-op mask
        if isinstance(ctl, Navigator):
            assert ctl.desired_heading(np.zeros(5), np.full(5, 90.0)).shape == (5,)
        else:
            assert ctl.step(np.zeros(5)).shape == (5,)

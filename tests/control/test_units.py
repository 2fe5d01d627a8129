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

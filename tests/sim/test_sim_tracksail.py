"""Tracksail's physics facts: polar, drift, turning every 0.5 s, dead band, integer headings."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sim_helpers import one_boat

from floats.sim.tracksail import polar_speed_ms

SETTINGS = settings(max_examples=40, deadline=None)


def best_sheet(theta):
    return max(0.0, abs(theta) - 90.0)


@pytest.mark.parametrize("theta", [0, 10, 30, 45, 60, 89, 90, 91, 120, 150, 179, 180])
def test_polar_at_best_trim(theta):
    """V sin(theta) below 90 deg off the wind, V beyond, 0 head to wind (drift switched off)."""
    v = 6.0
    w = one_boat(heading_deg=theta, wind_from_deg=0.0, wind_speed_ms=v, drift=0.0)
    w.step(0.0, best_sheet(theta))
    s = w.sensors()
    expected = v * math.sin(math.radians(theta)) if theta < 90 else v
    assert s.speed_ms[0] == pytest.approx(expected, abs=1e-12)
    # it moved that far along its heading in one tick
    h = math.radians(theta)
    assert s.x_m[0] == pytest.approx(expected * 0.1 * math.sin(h), abs=1e-12)
    assert s.y_m[0] == pytest.approx(expected * 0.1 * math.cos(h), abs=1e-12)
    assert polar_speed_ms(theta, v) == pytest.approx(expected, abs=1e-12)


def test_head_to_wind_is_zero_and_port_equals_starboard():
    assert polar_speed_ms(0.0, 7.0) == 0.0
    th = np.arange(0, 360, 7.0)
    assert np.allclose(polar_speed_ms(th, 5.0), polar_speed_ms(-th, 5.0))


@given(theta=st.floats(0, 180), sheet=st.floats(0, 90))
@SETTINGS
def test_thrust_formula_any_sheet(theta, sheet):
    """u = V |sin(theta - min(theta, sheet))|; never more than the best trim."""
    u = polar_speed_ms(theta, 5.0, sheet)
    assert u == pytest.approx(5.0 * abs(math.sin(math.radians(theta - min(theta, sheet)))))
    assert u <= polar_speed_ms(theta, 5.0) + 1e-12


def test_slack_sheet_luffs():
    w = one_boat(heading_deg=60.0, wind_from_deg=0.0, drift=0.0)
    w.step(0.0, 90.0)  # boom free at 60 deg: aligned with the wind
    assert w.sensors().speed_ms[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("wind_from", [0.0, 90.0, 200.0])
def test_leeway_drift(wind_from):
    """Head to wind the boat makes no way and is carried downwind at 0.05 V."""
    v = 8.0
    w = one_boat(heading_deg=wind_from, wind_from_deg=wind_from, wind_speed_ms=v)
    w.step(0.0, 0.0, ticks=20)
    s = w.sensors()
    to = math.radians(wind_from + 180.0)
    assert s.x_m[0] == pytest.approx(0.05 * v * 2.0 * math.sin(to), abs=1e-9)
    assert s.y_m[0] == pytest.approx(0.05 * v * 2.0 * math.cos(to), abs=1e-9)
    assert s.distance_m[0] == pytest.approx(0.05 * v * 2.0)


@given(r=st.floats(-90, 90), threads=st.integers(1, 3))
@SETTINGS
def test_turns_every_half_second_by_int_r_over_10_per_thread(r, threads):
    w = one_boat(heading_deg=100.0, rudder_threads=threads)
    for _ in range(4):
        w.step(r, 0.0)
        assert w.sensors().heading_deg[0] == 100.0  # nothing before 0.5 s
    w.step(r, 0.0)
    change = math.copysign(int(abs(r) / 10) * threads, r) if int(abs(r) / 10) else 0.0
    assert w.sensors().heading_deg[0] == (100.0 + change) % 360.0
    w.step(r, 0.0, ticks=5)
    assert w.sensors().heading_deg[0] == (100.0 + 2 * change) % 360.0


def test_default_two_threads_full_rudder():
    w = one_boat(heading_deg=0.0)
    w.step(90.0, 0.0, ticks=5)
    assert w.sensors().heading_deg[0] == 18.0
    w = one_boat(heading_deg=0.0)
    w.step(-90.0, 0.0, ticks=5)
    assert w.sensors().heading_deg[0] == 342.0  # counter-clockwise, wrapped


@given(r=st.floats(-9.999, 9.999))
@SETTINGS
def test_dead_band(r):
    w = one_boat(heading_deg=45.0)
    w.step(r, 0.0, ticks=100)
    assert w.sensors().heading_deg[0] == 45.0


@given(rudders=st.lists(st.floats(-90, 90), min_size=1, max_size=30))
@settings(max_examples=25, deadline=None)
def test_headings_stay_integer(rudders):
    w = one_boat(heading_deg=0.0, wind_from_deg=200.0)
    for r in rudders:
        w.step(r, 30.0, ticks=3)
        h = w.sensors().heading_deg[0]
        assert h == int(h) and 0 <= h < 360


@given(r=st.floats(-90, 90))
@SETTINGS
def test_smooth_variant(r):
    """smooth=True turns at r/10 * threads per 0.5 s, continuously, with no dead band."""
    w = one_boat(heading_deg=100.0, smooth=True)
    w.step(r, 0.0)
    h1 = w.sensors().heading_deg[0]
    assert h1 == pytest.approx((100.0 + r / 10 * 2 * 0.2) % 360.0, abs=1e-9)
    w.step(r, 0.0, ticks=4)
    h5 = w.sensors().heading_deg[0]
    assert ((h5 - 100.0 - r / 10 * 2 + 180) % 360 - 180) == pytest.approx(0.0, abs=1e-9)


def test_smooth_allows_any_dt_but_stepped_needs_whole_ticks():
    from floats.errors import FloatsError

    one_boat(dt_s=0.03, smooth=True)
    with pytest.raises(FloatsError, match="dt_s"):
        one_boat(dt_s=0.03)
    w = one_boat(dt_s=0.05, heading_deg=0.0)  # 10 ticks per 0.5 s
    w.step(50.0, 0.0, ticks=9)
    assert w.sensors().heading_deg[0] == 0.0
    w.step(50.0, 0.0)
    assert w.sensors().heading_deg[0] == 10.0


def test_nan_commands_are_zero():
    w = one_boat(heading_deg=30.0, wind_from_deg=0.0, drift=0.0)
    w.step(float("nan"), float("nan"), ticks=5)
    s = w.sensors()
    assert s.heading_deg[0] == 30.0  # NaN rudder -> centred
    assert s.rudder_deg[0] == 0.0 and s.sail_deg[0] == 0.0
    # NaN sheet -> 0 (sheeted in): V sin(30)
    assert s.speed_ms[0] == pytest.approx(7.0 * 0.5)


def test_commands_are_clipped():
    w = one_boat(heading_deg=0.0)
    w.step(500.0, -20.0, ticks=5)
    s = w.sensors()
    assert s.rudder_deg[0] == 90.0 and s.sail_deg[0] == 0.0
    assert s.heading_deg[0] == 18.0

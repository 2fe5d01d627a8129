"""The dynamic (Jaulin-style) boat stays physical: polar, inertia, rudder sense, no blow-up."""

import numpy as np
import pytest
from sim_helpers import one_boat

from floats.sim import Course, World, constant_wind
from floats.sim.dynamic import DEFAULT_PARAMS, polar_speed_ms

ANGLES = np.arange(0.0, 181.0, 10.0)


def test_polar_is_physical():
    p = polar_speed_ms(ANGLES, 1.0)
    assert np.all(p <= 1.0) and np.all(p >= -1e-9)  # never faster than the wind
    assert p[0] == pytest.approx(0.0, abs=1e-6)  # head to wind
    assert p[ANGLES == 30][0] < 0.15  # close-hauled is slow
    assert p[ANGLES == 90][0] > 0.4  # a beam reach is not
    assert 0.4 < p.max() < 0.9
    # documented values
    assert p[ANGLES == 90][0] == pytest.approx(0.577, abs=0.01)
    assert p[ANGLES == 180][0] == pytest.approx(0.667, abs=0.01)


def test_polar_scales_with_the_wind():
    assert np.allclose(polar_speed_ms(ANGLES, 6.0), 6.0 * polar_speed_ms(ANGLES, 1.0), atol=1e-9)


def hold(world, target_deg, sheet_deg, ticks):
    """Hold a heading with a proportional rudder, one tick at a time."""
    for _ in range(ticks):
        e = (target_deg - world.sensors().heading_deg + 180.0) % 360.0 - 180.0
        world.step(np.clip(5.0 * e, -90, 90), sheet_deg)


def test_inertia_speed_builds_and_coasts():
    w = one_boat(heading_deg=0.0, wind_from_deg=180.0, model="dynamic")
    w.step(0.0, 90.0)
    v1 = w.sensors().speed_ms[0]
    assert 0 < v1 < 0.1 * 0.667 * 7.0
    hold(w, 0.0, 90.0, 600)
    v_steady = w.sensors().speed_ms[0]
    assert v_steady == pytest.approx(0.667 * 7.0, rel=0.03)
    # the sail's lever arm makes the boat round up when left alone (weather helm)
    w.step(0.0, 90.0, ticks=100)
    assert abs((w.sensors().heading_deg[0] + 180) % 360 - 180) > 5.0
    # free the sail while running: the boom streams, no drive; the boat coasts down gradually
    w2 = one_boat(heading_deg=90.0, wind_from_deg=0.0, model="dynamic")
    w2.step(0.0, 45.0, ticks=20)
    v_before = w2.sensors().speed_ms[0]
    w2.step(0.0, 0.0)  # sheeted hard in abeam: almost no drive in this model
    assert 0.9 * v_before < w2.sensors().speed_ms[0] <= v_before + 0.1


@pytest.mark.parametrize("rudder, sense", [(60.0, 1.0), (-60.0, -1.0)])
def test_positive_rudder_turns_clockwise(rudder, sense):
    w = one_boat(heading_deg=0.0, wind_from_deg=180.0, model="dynamic")
    hold(w, 0.0, 90.0, 100)
    h0 = w.sensors().heading_deg[0]
    w.step(rudder, 90.0, ticks=20)
    turned = (w.sensors().heading_deg[0] - h0 + 180) % 360 - 180
    assert sense * turned > 5.0


def test_random_commands_stay_physical():
    n = 64
    rng = np.random.default_rng(3)
    course = Course("far", ((1e6, 0.0),), start_heading_deg=135.0)
    w = World(course, constant_wind(200.0, 5.0), list(range(n)), model="dynamic",
              time_limit_s=400)
    for k in range(400):
        if k % 5 == 0:
            r, sh = rng.uniform(-90, 90, n), rng.uniform(0, 90, n)
        w.step(r, sh, ticks=10)
        s = w.sensors()
        assert np.all(np.abs(s.speed_ms) <= 5.0)
        assert np.all(np.isfinite(s.x_m)) and np.all((s.heading_deg >= 0) & (s.heading_deg < 360))


def test_nan_commands_and_defaults():
    w = one_boat(heading_deg=0.0, wind_from_deg=180.0, model="dynamic")
    w.step(float("nan"), float("nan"), ticks=50)
    s = w.sensors()
    assert s.rudder_deg[0] == 0.0 and s.sail_deg[0] == 0.0
    assert s.heading_deg[0] == 0.0  # symmetric run, centred rudder: no turn
    assert len(DEFAULT_PARAMS) == 12


def test_rudder_max_option_changes_turning():
    a = one_boat(heading_deg=0.0, wind_from_deg=180.0, model="dynamic")
    b = one_boat(heading_deg=0.0, wind_from_deg=180.0, model="dynamic", rudder_max_deg=20.0)
    turned = []
    for w in (a, b):
        hold(w, 0.0, 90.0, 100)
        h0 = w.sensors().heading_deg[0]
        w.step(90.0, 90.0, ticks=10)
        turned.append((w.sensors().heading_deg[0] - h0 + 180) % 360 - 180)
    assert turned[0] > turned[1] > 0

"""Tracksail's metre grid <-> latitude / longitude."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from floats.sim.geo import M_PER_DEG_LAT, M_PER_DEG_LON, from_latlon, to_latlon


def test_origin_and_scale():
    assert to_latlon(0.0, 0.0) == (52.4, -4.1)
    lat, lon = to_latlon(0.0, 1000.0)
    assert lat - 52.4 == pytest.approx(1000.0 / (math.pi * 6371000.0 / 180.0))
    lat, lon = to_latlon(1000.0, 0.0)
    assert lon + 4.1 == pytest.approx(1000.0 / M_PER_DEG_LON)
    assert M_PER_DEG_LON == pytest.approx(M_PER_DEG_LAT * math.cos(math.radians(52.4)))


@given(x=st.floats(-5000, 5000), y=st.floats(-5000, 5000))
@settings(max_examples=50, deadline=None)
def test_round_trip(x, y):
    lat, lon = to_latlon(x, y)
    x2, y2 = from_latlon(lat, lon)
    assert x2 == pytest.approx(x, abs=1e-6) and y2 == pytest.approx(y, abs=1e-6)


def test_arrays():
    x = np.array([0.0, 10.0, -250.0])
    y = np.array([0.0, 500.0, 750.0])
    lat, lon = to_latlon(x, y)
    assert lat.shape == (3,) and np.allclose(from_latlon(lat, lon), (x, y))

"""Tracksail's metre grid <-> latitude / longitude.

Tracksail maps its flat metre grid (x east, y north) around the origin 52.4 N, -4.1 E (4.1 W, off
Aberystwyth). floats uses the equirectangular mapping on a sphere of the mean Earth radius
R = 6 371 000 m, with metres per degree taken at the origin's latitude::

    M_PER_DEG_LAT = pi R / 180                       = 111 194.93 m
    M_PER_DEG_LON = pi R / 180 * cos(52.4 deg)       =  67 845.05 m
    lat = 52.4 + y / M_PER_DEG_LAT,   lon = -4.1 + x / M_PER_DEG_LON

It is exact in both directions (to rounding) and accurate to well under a metre over the few
kilometres a course spans.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ORIGIN_LAT_DEG", "ORIGIN_LON_DEG", "M_PER_DEG_LAT", "M_PER_DEG_LON", "to_latlon",
           "from_latlon"]

ORIGIN_LAT_DEG = 52.4
ORIGIN_LON_DEG = -4.1
EARTH_RADIUS_M = 6_371_000.0
M_PER_DEG_LAT = math.pi * EARTH_RADIUS_M / 180.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(ORIGIN_LAT_DEG))


def to_latlon(x_m, y_m):
    """``(lat_deg, lon_deg)`` of grid point(s) ``(x_m, y_m)`` (scalars or arrays)."""
    lat = ORIGIN_LAT_DEG + np.asarray(y_m, dtype=float) / M_PER_DEG_LAT
    lon = ORIGIN_LON_DEG + np.asarray(x_m, dtype=float) / M_PER_DEG_LON
    if lat.ndim == 0:
        return float(lat), float(lon)
    return lat, lon


def from_latlon(lat_deg, lon_deg):
    """``(x_m, y_m)`` of ``(lat_deg, lon_deg)`` (scalars or arrays); inverts :func:`to_latlon`."""
    y = (np.asarray(lat_deg, dtype=float) - ORIGIN_LAT_DEG) * M_PER_DEG_LAT
    x = (np.asarray(lon_deg, dtype=float) - ORIGIN_LON_DEG) * M_PER_DEG_LON
    if x.ndim == 0:
        return float(x), float(y)
    return x, y

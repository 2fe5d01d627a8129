"""Helpers for the simulator tests."""

import numpy as np

from floats.sim import Course, constant_wind


def one_boat(heading_deg=0.0, wind_from_deg=0.0, wind_speed_ms=7.0, far=True, **kw):
    """A world of one boat with a constant wind and a waypoint far away (never reached)."""
    from floats.sim import World

    course = Course("far", ((0.0, 1e6),) if far else ((0.0, 250.0),),
                    start_heading_deg=heading_deg)
    return World(course, constant_wind(wind_from_deg, wind_speed_ms), [0], **kw)


def wrap180(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


